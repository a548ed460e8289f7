# SAC for the defend skill on the iiwa (`airhockey train sac --config THIS`): the run behind the
# shipped models/policies/iiwa/defend.pt (record in models/policies/iiwa/defend_training/: config,
# CSV log, learning curve, summary, evaluation). A residual policy on top of the along-path catch
# of DefendConfig (the policy file names it), 0.1 of the action box, starting from a zero mean.
# The env sees the commanded joints (as the defend task's agent does) and hands over to Home when
# the skill's done rule fires, so that a training episode is scored as the agent's would be. The
# seed's curriculum shape over 48 epochs of 30 episodes, on levels that end at SPEC section 7's
# defend starts (hard) from slower, straighter ones (easy); a bonus for the SPEC success; and the
# effort term (-mean(a^2) of the learned part per step), so that a correction is paid for and the
# catch is kept where a correction does not earn more. Sized for a 2-core machine: one worker,
# 100k env steps (the run on record: 1 597 s at 63 env steps/s, with evaluations beside it).
# Harness, 200 episodes on each of seeds 0-5 and 10-18: 2 743 / 3 000 against 2 758 for the catch
# alone (19 gained, 34 lost). The same config without the effort term (previous_run/ in the
# record) stopped fewer: 28 gained, 51 lost over 2 300 paired episodes.
env:  # the envs (EnvConfig, training/envs.py)
  task: defend
  robot: iiwa
  noise: true
  horizon: 500
  rewards: {success_bonus: 50.0, effort: 1.0}
  residual: 0.1
  commanded_joints: true
  hand_over: true
  seed: 0
total_steps: 100000
n_envs: 1
learning_rate: 0.0003
buffer_size: 100000
batch_size: 256
gamma: 0.99
tau: 0.005
learning_starts: 3000
train_freq: 1
gradient_steps: 1
hidden: [128, 128]
ent_coef: null  # learned (SB3's auto), starting at ent_coef_init
ent_coef_init: 0.1
episodes_per_epoch: 30
curriculum_epochs: 48
curriculum_levels:
  easy: {x: [0.45, 0.65], y: 0.4, speed: [1.0, 2.0], heading: 0.2}
  hard: {x: [0.29, 0.65], y: 0.4, speed: [1.0, 3.0], heading: 0.5}
checkpoint_every: 20000
torch_threads: 1
init_log_std: -1.5
