"""Glue between groundrl's emulator bridge and ale-py: the only Python of the project.

Every function takes plain values and returns plain values or the ALEInterface object."""

import random
import re

import ale_py
import ale_py.roms
import numpy as np

PINNED_ALE = "0.12.1"


def check():
    """Returns the ale-py version, raising if it is not the pinned one."""
    if ale_py.__version__ != PINNED_ALE:
        raise RuntimeError(f"ale-py {ale_py.__version__} is installed, groundrl needs {PINNED_ALE}")
    return ale_py.__version__


class Emu:
    """An ALEInterface (its methods are passed through) that also knows the one part of the
    emulator's state that the ALE's own state (cloneState) leaves out: the action sticky actions
    repeat, the last one the ALE actually applied. It follows the ALE's random generator with a
    copy (two draws per frame, player A's first: the action changes when the draw divided by
    2^32 - 1 is at least the sticky probability); a reset makes it NOOP, as in the ALE."""

    def __init__(self, ale, p):
        self.ale = ale
        self.p = float(p)
        self.last = ale_py.Action.NOOP
        self.rng = None  # the copy of the ALE's generator; None until the next frame syncs it

    def __getattr__(self, name):
        return getattr(self.ale, name)

    def act(self, action):
        if self.rng is None:
            self.rng = _generator(self.ale.cloneState(include_rng=True).serialize())
        draw = self.rng.getrandbits(32)
        self.rng.getrandbits(32)  # player B's draw
        if draw / 4294967295.0 >= self.p:
            self.last = action
        return self.ale.act(action)

    def reset_game(self):
        self.ale.reset_game()
        self.last = ale_py.Action.NOOP
        self.rng = None


def _rng_words(state):
    """The environment generator (mt19937: 624 words and the position) in a serialised ALE
    state of cloneState(include_rng=True): the last run of 625 numbers."""
    runs = re.findall(rb"(?:\d+ ){624}\d+", state)
    if not runs:
        raise ValueError("the ALE state holds no random generator")
    words = [int(w) for w in runs[-1].split()]
    if words[-1] > 624 or any(w >= 1 << 32 for w in words):
        raise ValueError("the ALE state's random generator is malformed")
    return tuple(words)


def _generator(state):
    g = random.Random()
    g.setstate((3, _rng_words(state), None))
    return g


def make(repeat_action_probability, max_frames):
    """An ALE with frame skip 1 (groundrl repeats frames itself, to modify RAM before each)."""
    ale_py.ALEInterface.setLoggerMode(ale_py.LoggerMode.Error)
    ale = ale_py.ALEInterface()
    ale.setFloat("repeat_action_probability", float(repeat_action_probability))
    ale.setInt("frame_skip", 1)
    ale.setInt("max_num_frames_per_episode", int(max_frames))
    return Emu(ale, repeat_action_probability)


def rom_path(game):
    """Path of a ROM bundled with ale-py, or None."""
    if game not in ale_py.roms.get_all_rom_ids():
        return None
    return str(ale_py.roms.get_rom_path(game))


def load(ale, rom, seed, mode, difficulty):
    """Seeds the ALE as gymnasium's reset(seed=s) does, loads the ROM and resets the game."""
    ss = np.random.SeedSequence(int(seed))
    _, ale_seed = ss.generate_state(n_words=2)
    ale.setInt("random_seed", int(np.array(ale_seed, dtype=np.uint32).astype(np.int32)))
    ale.loadROM(rom)
    if mode is not None:
        ale.setMode(int(mode))
    if difficulty is not None:
        ale.setDifficulty(int(difficulty))
    ale.reset_game()
    return None


def actions(ale):
    """The 18 ALE actions in ALE order."""
    return list(ale.getLegalActionSet())


def _holds(ram, conds):
    for idx, op, a, b in conds:
        v = ram[idx]
        if op == 0 and v != a:
            return False
        if op == 1 and v <= a:
            return False
        if op == 2 and not (a <= v % 8 <= b):
            return False
    return True


def frames(ale, action, n, first_writes, writes, screens):
    """HackAtari's step loop: before each of n frames make the RAM writes (first_writes before
    the first), each (index, value, conditions) written only if its conditions hold on the RAM
    before that frame; then emulate. An early frame that ends the game skips to the final frame.
    Returns (reward, game_over, truncated, lives, ram bytes, screens), where screens are the RGB
    bytes of the last two frames when asked for (else empty)."""
    reward = 0
    i = 0
    shots = []
    read_first = any(w[2] for w in first_writes)
    read_later = any(w[2] for w in writes)
    while i < n:
        todo = first_writes if i == 0 else writes
        ram = ale.getRAM().tobytes() if (read_first if i == 0 else read_later) else None
        for idx, val, conds in todo:
            if not conds or _holds(ram, conds):
                ale.setRAM(idx, val)
        reward += ale.act(action)
        if screens and i >= n - 2:
            shots.append(ale.getScreenRGB().tobytes())
        if i + 1 < n and ale.game_over(with_truncation=False):
            i = n - 1
        else:
            i += 1
    return int(reward), bool(ale.game_over(with_truncation=False)), bool(ale.game_truncated()), int(ale.lives()), ale.getRAM().tobytes(), shots



SNAPSHOT_TAG = b"groundrl-ale/1 "


def snapshot(emu):
    """The complete emulator state as bytes: a tag, the action sticky actions repeat, and the
    ALE's state with its random generator (its episode frame counter included)."""
    state = emu.ale.cloneState(include_rng=True).serialize()
    if emu.rng is not None and emu.rng.getstate()[1] != _rng_words(state):
        raise RuntimeError("groundrl's copy of the ALE's random generator fell out of step; the sticky action cannot be saved")
    return SNAPSHOT_TAG + bytes([emu.last.value]) + bytes(state)


def restore(emu, data):
    """Restores a state of `snapshot`: the ALE's state, then the sticky action, which the ALE
    keeps outside its state: it is set by emulating frames with it (the state is restored again
    after them) until the generator's draws say that the ALE took it."""
    data = bytes(data)
    if not data.startswith(SNAPSHOT_TAG) or len(data) <= len(SNAPSHOT_TAG) + 1:
        raise ValueError("not an emulator snapshot of groundrl")
    last = ale_py.Action(data[len(SNAPSHOT_TAG)])
    raw = data[len(SNAPSHOT_TAG) + 1:]
    try:
        state = ale_py.ALEState(raw)
        emu.ale.restoreState(state)
    except Exception as e:
        raise ValueError(f"not a complete ALE state of the loaded ROM ({len(raw)} bytes; ale-py: {e})") from None
    words = _rng_words(raw)
    if last != emu.last:
        if emu.p >= 1.0:
            raise ValueError("with sticky probability 1 the ALE never changes its action")
        if emu.p > 0.0:
            emu.rng = None
            emu.rng = random.Random()
            emu.rng.setstate((3, words, None))
            for _ in range(100000):
                emu.act(last)
                if emu.last == last:
                    break
            else:
                raise RuntimeError("the ALE did not take the saved sticky action")
            emu.ale.restoreState(state)
    emu.last = last
    emu.rng = random.Random()
    emu.rng.setstate((3, words, None))
    return None
