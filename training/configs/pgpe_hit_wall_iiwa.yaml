# PGPE on the hit skill's wall wait (`airhockey train pgpe --config THIS --workers 2`): theta
# stays at the reference's, and the search is over HitConfig.wall_wait_y alone, from its default
# 0.5 (past the rim line: never waits), scored on the harness's hit episodes (seeds 14000 +
# generation, 100 a generation) played by the hit task's hierarchical agent, noise on, agent step
# fixed at 1 ms.
skill: hit
robot: iiwa
generations: 6
pairs: 3
episodes: 100
sigma_init: 0.15
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 2.0
lr_sigma: 0.1
noise: true
horizon: 500
parameters: [wall_wait_y]
tune_theta: false
seed: 14
