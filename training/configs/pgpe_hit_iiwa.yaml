# PGPE on the hit skill (`airhockey train pgpe --config THIS --workers 2`): theta and the meeting
# strike's parameters (the run behind the contact, the strike's lead, the preferred meeting x, the
# follow-through, the reposition speed), scored on the harness's hit episodes (seeds 13000 +
# generation, 40 a generation) played by the hit task's hierarchical agent, noise on, agent step
# fixed at 1 ms.
# Not shipped. This file's run (767 s on 2 workers, 726 env steps/s, 6 generations of 12
# evaluations, 2880 episodes): the fitness of mu against the default's on each generation's
# episodes was -4.7 / +0.3 / -5.0 / +2.5 / -4.8 on generations 1-5 (the default 68.0 -> 87.8), so
# mu never pulled ahead; it ended at theta [0.009744, 0.03086, 0.000287, 9.698e-05], strike_run
# 0.1031, strike_lead 0.1938, meet_preferred_x 0.972, follow_through 0.2484, reposition_speed
# 0.790 (from 0.10 / 0.20 / 0.95 / 0.25 / 0.80).
# The run before (parameters [circle_clearance, strike_speed, aligned_deg], 4 pairs, 50 episodes,
# seed 12, 6 generations, 987 s): level on the held-out harness seeds 0-3 (`airhockey evaluate
# --task hit --episodes 200 --seed S --workers 2`): 646 / 800 against the default's 645 / 800.
# Before it (seeds 11000 +, 30 episodes, 9 generations, theta with strike_speed,
# mallet_restitution, strike_lead and head_on_strike_lead): 625 / 800 against 628 / 800.
# (Run before sigma's baseline became mu's fitness on the same episodes: the figures above
# were made with the running-mean baseline, and the file does not replay them exactly since.)
skill: hit
robot: iiwa
generations: 6
pairs: 5
episodes: 40
sigma_init: 0.15
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 1.0
lr_sigma: 0.1
noise: true
horizon: 500
parameters: [strike_run, strike_lead, meet_preferred_x, follow_through, reposition_speed]
seed: 13
