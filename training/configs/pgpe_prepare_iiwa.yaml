# PGPE on the prepare skill (`airhockey train pgpe --config THIS --workers 2`): theta and the push's
# tilt toward our goal (side pucks), its tilt toward the centre (back-band pucks) and its run past
# the puck centre, scored on the harness's prepare episodes (seeds 11000 + generation, 32 a
# generation) played by the prepare task's hierarchical agent, noise on, agent step fixed at 1 ms.
# Not shipped. This file's run (2 222 s on 2 workers, 562 env steps/s, 8 generations of 10
# evaluations, 2560 episodes): the fitness of mu against the default's on each generation's
# episodes was +2.5 / +1.3 / +0.9 / +1.6 / -1.9 / -0.6 / -0.6 on generations 1-7 (the push's
# speed theta[3] falling from 3.5e-3 to 2.7e-3), and mu ended at theta [0.009035, 0.02475,
# 0.00483, 0.002667], tilt_deg 9.50, end_tilt_deg 14.83, push_through 0.01002. On the held-out
# harness seeds 0-3 (`airhockey evaluate --task prepare --episodes 200 --seed S --workers 2`, an
# agent file setting the prepare config) it prepared 121 / 137 / 121 / 125 = 504 / 800 against
# the default's 128 / 128 / 122 / 126 = 504 / 800: 62 episodes won and 62 lost, level. (Screened
# beforehand on seeds 4 / 5 against generation 3's mu: 123 / 134 against 128 / 126.)
# An earlier run, its fitness scored by the prepare skill alone in its rig (horizon 300, seed 0;
# 14 generations): 143 / 300 held-out noise-on starts (seed 5) against the default's 146.
# (Run before sigma's baseline became mu's fitness on the same episodes: the figures above
# were made with the running-mean baseline, and the file does not replay them exactly since.)
skill: prepare
robot: iiwa
generations: 8
pairs: 4
episodes: 32
sigma_init: 0.2
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 1.0
lr_sigma: 0.1
noise: true
horizon: 500
parameters: [tilt_deg, end_tilt_deg, push_through]
seed: 11
