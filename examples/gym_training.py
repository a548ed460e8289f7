"""Train a skill through ``gymnasium.make`` on a registered env id.

Importing ``airhockey.training`` registers the ``AirHockey*-v0`` envs. By default this plays a
random policy for a few steps; ``--sac`` runs a smoke-sized stable-baselines3 SAC instead (the
full trainer with curriculum, checkpoints and logs is ``airhockey train sac``).

    python examples/gym_training.py --env AirHockeyHome-v0 --robot planar --steps 50
    python examples/gym_training.py --sac --steps 64
"""

import argparse

import gymnasium
import numpy as np

import airhockey.training  # noqa: F401  (registers the envs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--env",
        default="AirHockeyHome-v0",
        help="AirHockeyDefend-v0, AirHockeyCounterAttack-v0, AirHockeyHome-v0, AirHockeyHit-v0, AirHockeyPrepare-v0",
    )
    parser.add_argument("--robot", default="planar", help="iiwa or planar")
    parser.add_argument("--steps", type=int, default=50, help="env steps (control steps of 20 ms)")
    parser.add_argument("--sac", action="store_true", help="a smoke-sized SAC instead of a random policy")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    env = gymnasium.make(args.env, robot=args.robot)
    if args.sac:
        from stable_baselines3 import SAC

        model = SAC(
            "MlpPolicy",
            env,
            learning_starts=min(32, args.steps // 2),
            batch_size=32,
            buffer_size=max(1000, args.steps),
            seed=args.seed,
            verbose=0,
        )
        model.learn(total_timesteps=args.steps)
        print(f"SAC trained {model.num_timesteps} steps on {args.env} ({args.robot})")
        return

    observation, info = env.reset(seed=args.seed)
    rng = np.random.default_rng(args.seed)
    episodes, total_reward = 0, 0.0
    for _ in range(args.steps):
        action = rng.uniform(-1.0, 1.0, size=env.action_space.shape).astype(np.float32)
        observation, reward, terminated, truncated, info = env.step(action)
        total_reward += float(reward)
        if terminated or truncated:
            episodes += 1
            observation, info = env.reset()
    print(
        f"random policy: {args.steps} steps on {args.env} ({args.robot}), {episodes} episodes ended, "
        f"total reward {total_reward:.3f}"
    )


if __name__ == "__main__":
    main()
