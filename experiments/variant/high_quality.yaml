# @package _global_
# SDP on a fully trained policy's transitions (sec:transition_quality): fb.schedule.random_steps of
# them replace the random steps. The checkpoint comes from the experiment config's
# high_quality_policy key.
sdp: true
prior_policy: ${high_quality_policy}
