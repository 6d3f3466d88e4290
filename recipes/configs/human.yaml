# The paper's user study (Appendix, Human Subject Study Details): a person labels in a
# browser, with the study's budgets (48 cartpole / 40 pendulum, 8 / 10 per session) and SAC
# table (tab:SAC_hyperparams_human). Run once with sdp=true and once with sdp=false per
# participant; the page URL (with its secret token) is printed at start:
#   .venv/bin/python recipes/pebble.py --config-name human env_id=dmc:cartpole-swingup \
#       sdp=true human.participant=p01
# scale=cpu compresses the schedule (feedback every 5000 env steps instead of 20000) so a
# participant waits minutes, not an hour, between sessions; scale=paper is the study's.
defaults:
  - pebble
  - _self_
env_id: dmc:cartpole-swingup
experiment: human
feedback: preference
scale: cpu
fb:
  queries:
    teacher: human
run_dir: runs/human/${human.participant}/${slug:${env_id}}/${sdp_name:${sdp}}/seed${seed}
