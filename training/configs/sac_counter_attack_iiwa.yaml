# SAC for the counter-attack skill on the iiwa (`airhockey train sac --config THIS`). Shipped: the
# 100k checkpoint of this run (150k env steps, 1 555 s at 96 env steps/s), chosen on 100 SPEC
# starts of seed 1 (50k / 75k / 100k / 125k / 150k: 60 / 65 / 75 / 68 / 67; the fallback 74).
# On held-out starts it is level with the strike fallback: 197 / 300 against 197 / 300 (seed 0),
# 207 / 300 against 202 / 300 (seed 2); the record is models/policies/iiwa/counter_attack_training/.
# (An earlier run without the success bonus: 71 / 100 against 73 / 100.) One worker; a residual
# policy on top of the strike fallback (0.4 of the action box, starting from a zero mean); the
# seed's curriculum shape over 40 epochs of 30 episodes with the hard level's speeds widened to
# 1-5 m/s (the SPEC starts' 1-3 m/s included); a bonus for the SPEC success.
env:  # the envs (EnvConfig, training/envs.py)
  task: counter_attack
  robot: iiwa
  noise: true
  horizon: 150
  rewards: {success_bonus: 50.0}
  residual: 0.4
  seed: 0
total_steps: 150000
n_envs: 1
learning_rate: 0.0003
buffer_size: 150000
batch_size: 256
gamma: 0.99
tau: 0.005
learning_starts: 5000
train_freq: 1
gradient_steps: 1
hidden: [128, 128]
ent_coef: null  # learned (SB3's auto), starting at ent_coef_init
ent_coef_init: 0.1
episodes_per_epoch: 30
curriculum_epochs: 40
curriculum_levels: {hard: {speed: [1.0, 5.0]}}
checkpoint_every: 25000
torch_threads: 1
init_log_std: -1.5
