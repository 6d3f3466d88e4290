# The paper's user study for one participant (Appendix, Human Subject Study Details): an
# SDP + PEBBLE run and a PEBBLE run, one after the other, in an order drawn per participant
# and written to <study_dir>/study.json before the first run. The runs are named run_A and
# run_B by position only. Every key is read by recipes/human_study.py.
#   .venv/bin/python recipes/human_study.py participant=p01 env_id=dmc:cartpole-swingup
# Re-running the same command resumes: a finished run is skipped by the pebble recipe.
participant: ???            # the participant's pseudonym (letters, digits, _ and -)
env_id: dmc:cartpole-swingup
seed: 0                     # the training seed of both runs (one seed of each algorithm)
# Draws the order with the participant id (SHA-256); keep it secret from participants and
# change it for a new cohort. A study on disk must be resumed with its recorded salt.
salt: sdp-human-study
# Overrides for both runs of the pebble recipe's `human` config, as quoted strings, e.g.
# 'overrides=["scale=paper","device=cuda","human.port=8770","human.open_browser=true"]'.
overrides: []
# The optional demographic survey (participant.json, apart from the labels), on the
# labelling page's final screen; after both runs the study waits for it (Ctrl-C skips).
form: true
study_dir: runs/human_study/${participant}

hydra:
  run:
    dir: ${study_dir}
  job:
    chdir: false
