#!/usr/bin/env python3
"""Generate OCAtari/HackAtari parity fixtures for groundrl's object extraction.

Usage::

    python make_object_fixtures.py OUT_DIR

Requires the reference Python packages (used as libraries only, nothing is
copied from them)::

    pip install ocatari==2.2.1 hackatari==0.0.6 ale-py==0.12.1

For every run below this writes ``OUT_DIR/<game>_<run>.jsonl.gz``, a gzip
(mtime 0, so byte-identical on every invocation) JSON-lines file:

* line 1, ``{"kind": "meta", ...}``: game, run name, policy, seed, modifs,
  hud flag, package versions, frameskip and sticky-action probability.
* then one line per reset and per step::

      {"kind": "reset"|"step", "action": A, "reward": R, "terminated": bool,
       "truncated": bool, "ram": [128 ints], "objects": [slot, ...]}

  ``action``, ``reward`` (the env's reward summed over the frameskip) and
  ``truncated`` are present on step lines only.  ``ram`` is the RAM exactly as
  OCAtari's detection read it (captured inside the detection call).
  ``objects`` is the complete hud=True slot list in OCAtari's order (43 slots
  for Kangaroo, 45 for Seaquest); each slot is ``null`` for NoObject, else
  ``[category, x, y, w, h, orientation, value]`` where ``orientation`` is the
  integer value of OCAtari's ``Orientation`` enum (or null when the object has
  none) and ``value`` is the integer ``value`` attribute (or null when the
  object's class has no such attribute).

When an episode ends (terminated or truncated) the env is reset without a seed
and the reset is recorded as a "reset" line; OCAtari re-creates its object list
on reset.

Determinism: the first reset uses ``reset(seed=S)``; Python's ``random``
(used by HackAtari) is seeded with S before the env is built; the random policy
uses ``numpy.random.default_rng(S)``.  HackAtari applies its modifications in
``set`` iteration order, which depends on the string-hash seed, so the script
re-executes itself with ``PYTHONHASHSEED=0`` if that is not already set.

Checks performed (the script fails loudly if any does not hold):
* package versions, frameskip 4 and repeat_action_probability 0.25;
* OCAtari's step return order (obs, reward, truncated, terminated, info) is
  cross-checked against ALE's own game-over / truncation flags;
* the RAM seen by the detection equals ``env.get_ram()`` after the call returns;
* slot-list lengths (43/45 with hud, 40/42 without);
* ``hudcheck_s5``: a hud=False env driven with the same seed and actions yields
  exactly the first 40/42 slots of the hud=True list on every detection;
* ``scripted_child`` (Kangaroo) reaches the top floor (r[16] becomes 0) and the
  level bonus is paid afterwards;
* ``scripted_rescue`` (Seaquest) surfaces with six divers (a detection with
  r[97] = 13 after one with r[97] > 13, while r[62] = 6).
"""

from __future__ import annotations

import gzip
import importlib.metadata
import io
import json
import os
import random
import sys
from dataclasses import dataclass, field
from typing import Callable, Optional

if os.environ.get("PYTHONHASHSEED") != "0":
    # Make HackAtari's set-ordered modification list reproducible.
    os.environ["PYTHONHASHSEED"] = "0"
    os.execv(sys.executable, [sys.executable] + sys.argv)

import numpy as np  # noqa: E402
from hackatari import HackAtari  # noqa: E402
from ocatari.core import OCAtari  # noqa: E402
from ocatari.ram.game_objects import NoObject, Orientation  # noqa: E402

VERSIONS = {"ocatari": "2.2.1", "hackatari": "0.0.6", "ale_py": "0.12.1"}
ENV_IDS = {"kangaroo": "ALE/Kangaroo-v5", "seaquest": "ALE/Seaquest-v5"}
N_SLOTS = {"kangaroo": (40, 43), "seaquest": (42, 45)}  # (hud off, hud on)
FRAMESKIP = 4
STICKY = 0.25
N_ACTIONS = 18
STICKY_POLICY_REPEAT = 0.75  # random policy: repeat previous action with this prob.

# ALE action ids (full 18-action set = minimal set for both games).
NOOP, FIRE, UP, RIGHT, LEFT, DOWN = 0, 1, 2, 3, 4, 5
UPRIGHT, UPLEFT, DOWNRIGHT, DOWNLEFT = 6, 7, 8, 9

KANGAROO_STAGE1 = ["disable_monkeys", "disable_thrown_coconut", "disable_coconut",
                   "change_level_0", "randomize_kangaroo_position"]
KANGAROO_STAGE2 = ["disable_coconut", "change_level_0", "randomize_kangaroo_position"]
KANGAROO_SAFE_L0 = ["disable_monkeys", "disable_thrown_coconut", "disable_coconut",
                    "change_level_0"]

KANGAROO_CHILD_MAX_STEPS = 1500
KANGAROO_CHILD_TAIL = 80      # steps recorded after reaching the top floor
SEAQUEST_RESCUE_MAX_STEPS = 4000
SEAQUEST_RESCUE_TAIL = 60     # steps recorded after surfacing with six divers


# --------------------------------------------------------------------------
# Serialisation
# --------------------------------------------------------------------------

def _int(v) -> int:
    return int(v)


def serialize_object(obj) -> Optional[list]:
    """``null`` for NoObject, else [category, x, y, w, h, orientation, value]."""
    if isinstance(obj, NoObject):
        return None
    orientation = obj.orientation
    if orientation is not None:
        if not isinstance(orientation, Orientation):
            raise TypeError(f"{obj.category}: unexpected orientation {orientation!r}")
        orientation = orientation.value
    value = getattr(obj, "value", None)
    if value is not None:
        value = _int(value)
    return [obj.category, _int(obj.x), _int(obj.y), _int(obj.w), _int(obj.h),
            orientation, value]


class Capabilities:
    """Records which classes were seen carrying an orientation / a value."""

    def __init__(self):
        self.seen: dict[tuple[str, str], dict[str, set]] = {}

    def add(self, game: str, objects):
        for o in objects:
            if isinstance(o, NoObject):
                continue
            entry = self.seen.setdefault((game, o.category),
                                         {"orientation": set(), "value": set()})
            entry["orientation"].add("none" if o.orientation is None
                                     else o.orientation.name)
            entry["value"].add("attr" if hasattr(o, "value") else "none")

    def report(self) -> str:
        lines = ["class capabilities observed (orientation values / value attribute):"]
        for (game, cat), e in sorted(self.seen.items()):
            lines.append(f"  {game:9s} {cat:18s} orientation={sorted(e['orientation'])} "
                         f"value={sorted(e['value'])}")
        return "\n".join(lines)


CAPS = Capabilities()


# --------------------------------------------------------------------------
# Environment handling
# --------------------------------------------------------------------------

def make_env(game: str, modifs: list[str], hud: bool, seed: int):
    """Build the env: plain OCAtari without modifs, HackAtari with modifs."""
    random.seed(seed)  # HackAtari draws from Python's global `random`.
    if modifs:
        env = HackAtari(ENV_IDS[game], modifs=list(modifs), mode="ram", hud=hud,
                        render_mode=None)
        assert env._frameskip == FRAMESKIP
        assert env._env.unwrapped._frameskip == 1  # HackAtari repeats frames itself
        # HackAtari silently ignores unknown names: make sure every name took effect.
        assert len(env.step_modifs) == len(set(modifs)), \
            f"unknown HackAtari modifs among {modifs}"
    else:
        env = OCAtari(ENV_IDS[game], mode="ram", hud=hud, render_mode=None)
        assert env._env.unwrapped._frameskip == FRAMESKIP
    ale = env._env.unwrapped.ale
    assert abs(ale.getFloat("repeat_action_probability") - STICKY) < 1e-9
    # Capture the RAM exactly as the detection reads it.
    inner_detect = env.detect_objects
    captured = {}

    def detect_and_capture():
        captured["ram"] = [int(b) for b in ale.getRAM()]
        inner_detect()

    env.detect_objects = detect_and_capture
    env._captured = captured
    return env


class Recorder:
    """Drives one env and writes the JSON-lines records."""

    def __init__(self, game: str, env, fh, shadow=None):
        self.game, self.env, self.fh, self.shadow = game, env, fh, shadow
        self.steps = 0
        self.last_ram: list[int] = []
        self.prev_ram: list[int] = []

    def _snapshot(self, env, hud_on: bool):
        ram = env._captured["ram"]
        after = [int(b) for b in env.get_ram()]
        assert ram == after, "RAM changed between detection and return"
        objs = env.objects
        n_off, n_on = N_SLOTS[self.game]
        assert len(objs) == (n_on if hud_on else n_off), len(objs)
        return ram, [serialize_object(o) for o in objs]

    def _check_shadow(self, ram, objects):
        if self.shadow is None:
            return
        sram, sobjs = self._snapshot(self.shadow, hud_on=False)
        assert sram == ram, f"hud=False env diverged in RAM at step {self.steps}"
        n_off = N_SLOTS[self.game][0]
        if sobjs != objects[:n_off]:
            diff = [(i, a, b) for i, (a, b) in enumerate(zip(sobjs, objects)) if a != b]
            raise AssertionError(f"{self.game}: hud=False list is not a prefix of the "
                                 f"hud=True list at step {self.steps}: {diff}")

    def _write(self, rec: dict):
        self.fh.write(json.dumps(rec, separators=(",", ":")) + "\n")

    def reset(self, seed: Optional[int] = None):
        kw = {} if seed is None else {"seed": seed}
        self.env.reset(**kw)
        if self.shadow is not None:
            self.shadow.reset(**kw)
        ram, objects = self._snapshot(self.env, hud_on=True)
        self._check_shadow(ram, objects)
        CAPS.add(self.game, self.env.objects)
        ale = self.env._env.unwrapped.ale
        terminated = bool(ale.game_over(with_truncation=False))
        self.prev_ram, self.last_ram = ram, ram
        self._write({"kind": "reset", "terminated": terminated, "ram": ram,
                     "objects": objects})

    def step(self, action: int):
        """One agent step; resets (and records the reset) when the episode ends."""
        # OCAtari 2.2.1 (and HackAtari 0.0.6) return (obs, reward, truncated, terminated, info).
        _, reward, truncated, terminated, _ = self.env.step(action)
        ale = self.env._env.unwrapped.ale
        assert bool(terminated) == bool(ale.game_over(with_truncation=False))
        assert bool(truncated) == bool(ale.game_truncated())
        if self.shadow is not None:
            self.shadow.step(action)
        ram, objects = self._snapshot(self.env, hud_on=True)
        self._check_shadow(ram, objects)
        CAPS.add(self.game, self.env.objects)
        self.steps += 1
        self.prev_ram, self.last_ram = self.last_ram, ram
        self._write({"kind": "step", "action": int(action), "reward": float(reward),
                     "terminated": bool(terminated), "truncated": bool(truncated),
                     "ram": ram, "objects": objects})
        if terminated or truncated:
            self.reset()
        return reward, bool(terminated or truncated)


# --------------------------------------------------------------------------
# Policies
# --------------------------------------------------------------------------

def random_policy(rec: Recorder, seed: int, n_steps: int):
    """Uniform over 18 actions, repeating the previous one with prob. 0.75."""
    rng = np.random.default_rng(seed)
    action = int(rng.integers(N_ACTIONS))
    for _ in range(n_steps):
        if rng.random() >= STICKY_POLICY_REPEAT:
            action = int(rng.integers(N_ACTIONS))
        rec.step(action)


def kangaroo_child_policy(rec: Recorder, seed: int, n_steps: int):
    """Climb the three level-0 ladders to the top floor, then idle.

    Reads RAM only: player row r[16] (18 bottom, 12 floor 1, 6 floor 2, 0 top)
    and x = r[17] + 15.  Level-0 ladders (OCAtari boxes x..x+8): bottom->1 at
    x 132 (right), 1->2 at x 20 (left), 2->top at x 132 (right).  The player
    climbs when pressing UP with its x about 2 px right of the ladder box's x.
    """
    del seed, n_steps

    def floor_of(row: int) -> int:
        if row >= 15:
            return 0
        if row >= 9:
            return 1
        if row >= 1:
            return 2
        return 3

    ladder_x = {0: 134, 1: 21, 2: 134}
    goal_step = bonus = None
    while rec.steps < KANGAROO_CHILD_MAX_STEPS:
        r = rec.last_ram
        if goal_step is not None:
            action = NOOP
        else:
            row, x, pose = r[16], r[17] + 15, r[18]
            tx = ladder_x.get(floor_of(row))
            if tx is None or pose in (39, 47):   # top reached / climbing
                action = UP if tx is not None else NOOP
            elif x < tx - 1:
                action = RIGHT
            elif x > tx + 1:
                action = LEFT
            else:
                action = UP
        reward, _ = rec.step(action)
        r = rec.last_ram
        if goal_step is None and r[16] == 0 and rec.prev_ram[16] != 0:
            goal_step = rec.steps
            print(f"    kangaroo scripted_child: top floor (r[16]=0) reached at step {goal_step}")
        elif goal_step is not None and bonus is None and reward > 0:
            bonus = (rec.steps, reward)
            print(f"    kangaroo scripted_child: level bonus {reward:g} at step {rec.steps}")
        if goal_step is not None and rec.steps >= goal_step + KANGAROO_CHILD_TAIL:
            break
    assert goal_step is not None, "scripted_child did not reach the child"
    assert bonus is not None, "scripted_child: no level bonus after reaching the top"


def seaquest_rescue_policy(rec: Recorder, seed: int, n_steps: int):
    """Collect six divers (steering at OCAtari's Diver objects), then surface.

    Player x = r[70], y = r[97] + 33 (r[97] = 13 is the surface).  While
    collecting, the target depth is kept at y >= 70 so the sub never surfaces
    (surfacing with 1-5 divers would cost one).  Goal: a detection with
    r[97] = 13 following one with r[97] > 13 while r[62] = 6.
    """
    del seed, n_steps
    moves = {(0, 0): NOOP, (0, -1): UP, (0, 1): DOWN, (1, 0): RIGHT, (-1, 0): LEFT,
             (1, -1): UPRIGHT, (-1, -1): UPLEFT, (1, 1): DOWNRIGHT, (-1, 1): DOWNLEFT}

    def sign(d: int, tol: int = 2) -> int:
        return 0 if abs(d) <= tol else (1 if d > 0 else -1)

    goal_step = None
    while rec.steps < SEAQUEST_RESCUE_MAX_STEPS:
        r = rec.last_ram
        px, py, collected = r[70], r[97] + 33, r[62]
        if goal_step is not None:
            action = NOOP
        elif collected >= 6:
            action = UP
        else:
            divers = [o for o in rec.env.objects if o.category == "Diver"]
            if divers:
                d = min(divers, key=lambda o: abs(o.x - px) + abs(o.y - py))
                tx, ty = d.x - 4, d.y
            else:
                tx, ty = 76, 93
            ty = max(ty, 70)
            action = moves[(sign(tx - px), sign(ty - py))]
        rec.step(action)
        r, p = rec.last_ram, rec.prev_ram
        if goal_step is None and r[97] == 13 and p[97] > 13 and r[62] == 6:
            goal_step = rec.steps
            print(f"    seaquest scripted_rescue: surfaced with 6 divers at step {goal_step}")
        if goal_step is not None and rec.steps >= goal_step + SEAQUEST_RESCUE_TAIL:
            break
    assert goal_step is not None, "scripted_rescue did not complete a six-diver rescue"


# --------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------

@dataclass
class Run:
    game: str
    name: str
    policy: str               # "random" | "scripted"
    seed: int
    steps: int                # step budget (scripted runs: informational cap)
    modifs: list = field(default_factory=list)
    hudcheck: bool = False
    controller: Optional[Callable] = None


RUNS = [
    Run("kangaroo", "random_s0", "random", 0, 400),
    Run("kangaroo", "random_s1", "random", 1, 400),
    Run("kangaroo", "random_s2", "random", 2, 400),
    Run("kangaroo", "stage1_s0", "random", 0, 400, KANGAROO_STAGE1),
    Run("kangaroo", "stage2_s1", "random", 1, 400, KANGAROO_STAGE2),
    Run("kangaroo", "level1_s3", "random", 3, 300, ["change_level_1"]),
    Run("kangaroo", "level2_s4", "random", 4, 300, ["change_level_2"]),
    Run("kangaroo", "hudcheck_s5", "random", 5, 100, hudcheck=True),
    Run("kangaroo", "scripted_child", "scripted", 0, KANGAROO_CHILD_MAX_STEPS,
        KANGAROO_SAFE_L0, controller=kangaroo_child_policy),
    Run("seaquest", "random_s0", "random", 0, 400),
    Run("seaquest", "random_s1", "random", 1, 400),
    Run("seaquest", "random_s2", "random", 2, 400),
    Run("seaquest", "stage1_s0", "random", 0, 400, ["disable_enemies"]),
    Run("seaquest", "oxygen_s1", "random", 1, 300, ["unlimited_oxygen"]),
    Run("seaquest", "hudcheck_s5", "random", 5, 100, hudcheck=True),
    # Not in the original run list: in plain random play the first submarine
    # lane (and with it Submarine / EnemyMissile objects) only shows up after
    # several hundred steps (seed-dependent), and none of the 400-step runs
    # above contain one; with seed 4 the first appears at step ~336.
    Run("seaquest", "random_long_s4", "random", 4, 800),
    Run("seaquest", "scripted_rescue", "scripted", 0, SEAQUEST_RESCUE_MAX_STEPS,
        ["disable_enemies", "unlimited_oxygen"], controller=seaquest_rescue_policy),
]


def check_versions():
    for pkg, want in VERSIONS.items():
        have = importlib.metadata.version(pkg.replace("_", "-"))
        assert have == want, f"{pkg} {have} installed, fixtures need {want}"


def do_run(run: Run, out_dir: str) -> tuple[str, int, int]:
    path = os.path.join(out_dir, f"{run.game}_{run.name}.jsonl.gz")
    env = make_env(run.game, run.modifs, hud=True, seed=run.seed)
    shadow = make_env(run.game, run.modifs, hud=False, seed=run.seed) if run.hudcheck else None
    meta = {"kind": "meta", "game": run.game, "run": run.name, "policy": run.policy,
            "seed": run.seed, "modifs": list(run.modifs), "hud": True,
            "ocatari": VERSIONS["ocatari"], "hackatari": VERSIONS["hackatari"],
            "ale_py": VERSIONS["ale_py"], "frameskip": FRAMESKIP,
            "repeat_action_probability": STICKY,
            "env_id": ENV_IDS[run.game],
            "wrapper": "HackAtari" if run.modifs else "OCAtari"}
    with open(path, "wb") as raw, \
            gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as gz:
        fh = io.TextIOWrapper(gz, encoding="utf-8", newline="\n")
        fh.write(json.dumps(meta, separators=(",", ":")) + "\n")
        rec = Recorder(run.game, env, fh, shadow)
        rec.reset(seed=run.seed)
        if run.controller is None:
            random_policy(rec, run.seed, run.steps)
        else:
            run.controller(rec, run.seed, run.steps)
        fh.flush()
        fh.detach()
    env.close()
    if shadow is not None:
        shadow.close()
        print(f"    {run.game} {run.name}: hud=False list == first "
              f"{N_SLOTS[run.game][0]} slots of hud=True list on every detection")
    return path, rec.steps, os.path.getsize(path)


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        print("usage: python make_object_fixtures.py OUT_DIR", file=sys.stderr)
        return 2
    out_dir = argv[1]
    os.makedirs(out_dir, exist_ok=True)
    check_versions()
    rows = []
    for run in RUNS:
        print(f"  {run.game} {run.name} ...", flush=True)
        rows.append(do_run(run, out_dir))
    print()
    print(CAPS.report())
    print()
    width = max(len(os.path.basename(p)) for p, _, _ in rows)
    print(f"{'file':{width}s}  {'steps':>6s}  {'bytes':>9s}")
    for p, steps, size in rows:
        print(f"{os.path.basename(p):{width}s}  {steps:6d}  {size:9d}")
    total = sum(s for _, _, s in rows)
    print(f"{'total':{width}s}  {sum(n for _, n, _ in rows):6d}  {total:9d}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
