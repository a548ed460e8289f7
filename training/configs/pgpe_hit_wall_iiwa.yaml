# PGPE on the hit skill's wall wait (`airhockey train pgpe --config THIS --workers 2`): theta
# stays at the reference's, and the search is over HitConfig.wall_wait_y alone, from its default
# 0.5 (past the rim line: never waits), scored on the harness's hit episodes (seeds 14000 +
# generation, 100 a generation) played by the hit task's hierarchical agent, noise on, agent step
# fixed at 1 ms.
# Shipped (models/theta/iiwa/hit.json). This file's run: 1525 s on 2 workers, 632 env steps/s,
# 6 generations of 8 evaluations (mu, 3 pairs, the default), 4800 episodes; wall_wait_y 0.5 ->
# 0.442 / 0.448 / 0.421 / 0.422 / 0.439 -> 0.441; mu against the default on each generation's
# episodes +1.0 / +1.9 / +1.2 / -1.0 / +1.9 (generations 1-5). Held out (harness seeds 0-3, 200
# episodes each, `--fixed-step-ms 1`): 657 / 800 against 644 / 800 (17 gained, 4 lost).
# (Run before sigma's baseline became mu's fitness on the same episodes: the figures above
# were made with the running-mean baseline, and the file does not replay them exactly since.)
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
