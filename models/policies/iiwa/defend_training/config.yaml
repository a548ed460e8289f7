task: defend
robot: iiwa
total_steps: 120000
n_envs: 1
learning_rate: 0.0003
buffer_size: 120000
batch_size: 256
gamma: 0.99
tau: 0.005
learning_starts: 5000
train_freq: 1
gradient_steps: 1
hidden:
- 128
- 128
ent_coef: auto_0.1
episodes_per_epoch: 30
curriculum_epochs: 50
curriculum_levels:
  hard:
    speed:
    - 1.0
    - 5.0
noise: true
horizon: 150
rewards:
  success_bonus: 50.0
checkpoint_every: 20000
home_starts: null
home_random_puck: true
residual: 0.4
residual_fade: 0.0
torch_threads: 1
init_log_std: -1.5
seed: 0
