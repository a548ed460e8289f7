task: defend
robot: iiwa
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
hidden:
- 128
- 128
ent_coef: auto_0.1
episodes_per_epoch: 30
curriculum_epochs: 48
curriculum_levels:
  easy:
    x:
    - 0.45
    - 0.65
    y: 0.4
    speed:
    - 1.0
    - 2.0
    heading: 0.2
  hard:
    x:
    - 0.29
    - 0.65
    y: 0.4
    speed:
    - 1.0
    - 3.0
    heading: 0.5
noise: true
horizon: 500
rewards:
  success_bonus: 50.0
checkpoint_every: 20000
home_starts: null
home_random_puck: true
residual: 0.1
residual_fade: 0.0
commanded_joints: true
hand_over: true
torch_threads: 1
init_log_std: -1.5
seed: 0
