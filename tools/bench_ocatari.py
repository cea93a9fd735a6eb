"""Steps per second of OCAtari 2.2.1 (ram mode) and HackAtari 0.0.6 with the thesis' stage-1
modifications, timed like `groundrl bench env` (random actions, one env, auto-reset), for the
comparison in README.md. Run in an environment with ocatari==2.2.1 hackatari==0.0.6:

    python tools/bench_ocatari.py kangaroo 4000
"""

import json
import random
import sys
import time

STAGE1 = {
    "kangaroo": ["disable_monkeys", "disable_coconut", "disable_thrown_coconut", "change_level_0", "randomize_kangaroo_position"],
    "seaquest": ["disable_enemies"],
}


def timed(env, steps):
    rng = random.Random(1)
    env.reset(seed=0)
    t = time.perf_counter()
    for _ in range(steps):
        out = env.step(rng.randrange(18))
        if out[2] or out[3]:
            env.reset()
    return steps / (time.perf_counter() - t)


def main():
    game, steps = sys.argv[1], int(sys.argv[2])
    from ocatari.core import OCAtari
    from hackatari import HackAtari

    env_id = f"ALE/{game.capitalize()}-v5"
    plain = timed(OCAtari(env_id, mode="ram", hud=False, render_mode=None), steps)
    hacked = timed(HackAtari(env_id, modifs=STAGE1[game], mode="ram", hud=False, render_mode=None), steps)
    print(json.dumps({"game": game, "steps": steps, "ocatari_steps_per_sec": plain, "hackatari_stage1_steps_per_sec": hacked}))


if __name__ == "__main__":
    main()
