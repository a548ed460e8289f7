# PGPE on the prepare theta (`airhockey train pgpe --config THIS --workers 1`), scored on the
# harness's prepare episodes (seeds 11000 + generation) by the prepare task's hierarchical agent.
# Not yet run with that fitness. Not shipped: an earlier run, its fitness scored by the prepare
# skill alone in its rig (horizon 300, seed 0; 14 generations, 1 622 s on one worker beside other
# jobs), moved theta to [0.01079, 0.03054, 0.006009, 0.003312] (from [0.01, 0.03, 0.005,
# 0.0035]), and on 300 held-out noise-on starts (seed 5) that theta prepared 143 pucks against the
# default's 146.
skill: prepare
robot: iiwa
generations: 14
pairs: 4
episodes: 12
sigma_init: 0.3
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 1.0
lr_sigma: 0.1
noise: true
horizon: 500
seed: 11
