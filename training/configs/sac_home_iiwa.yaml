# SAC for the home skill on the iiwa (`airhockey train sac --config THIS`; not shipped: the policy
# reached home in 30 / 30 episodes but more slowly than the rule-based fallback), from
# configurations harvested from the other skills' episodes (`airhockey harvest --episodes 10
# --out training/data/home_starts_iiwa.npz`). A residual policy on top of the ee-PD fallback
# (residual 0.3 of the action box).
task: home
robot: iiwa
total_steps: 40000
n_envs: 1
learning_rate: 0.0003
buffer_size: 40000
batch_size: 256
gamma: 0.98
tau: 0.005
learning_starts: 2000
hidden: [128, 128]
ent_coef: auto_0.1
episodes_per_epoch: 30
curriculum_epochs: 60
noise: true
horizon: 100
checkpoint_every: 10000
home_starts: training/data/home_starts_iiwa.npz
residual: 0.3
torch_threads: 1
init_log_std: -1.5
seed: 0
