# SAC for the home skill on the iiwa: the shipped run (`airhockey train sac --config THIS`,
# models/policies/iiwa/home.pt and its record in models/policies/iiwa/home_training/; 80k env
# steps, 872 s at 92 env steps/s on one core while other runs shared the machine), from
# configurations harvested from the other skills' episodes (`airhockey harvest --episodes 10
# --out training/data/home_starts_iiwa.npz`), with the puck anywhere on the table
# (home_random_puck, the default). A residual policy on top of the ee-PD fallback (0.3 of the
# action box, starting from a zero mean) that fades out within 0.2 rad of q_home, so that the
# fallback settles the arm at home: without the fade a policy left a steady offset of about 0.1 rad,
# and one trained with the puck waiting on the opponent's half went wrong when the puck was elsewhere.
env:  # the envs (EnvConfig, training/envs.py)
  task: home
  robot: iiwa
  noise: true
  horizon: 100
  home_starts: training/data/home_starts_iiwa.npz
  home_random_puck: true
  residual: 0.3
  residual_fade: 0.2
  seed: 0
total_steps: 80000
n_envs: 1
learning_rate: 0.0003
buffer_size: 80000
batch_size: 256
gamma: 0.98
tau: 0.005
learning_starts: 2000
hidden: [128, 128]
ent_coef: null  # learned (SB3's auto), starting at ent_coef_init
ent_coef_init: 0.1
episodes_per_epoch: 30
curriculum_epochs: 60
checkpoint_every: 10000
torch_threads: 1
init_log_std: -1.5
