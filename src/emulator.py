"""Glue between groundrl's emulator bridge and ale-py: the only Python of the project.

Every function takes plain values and returns plain values or the ALEInterface object."""

import ale_py
import ale_py.roms
import numpy as np

PINNED_ALE = "0.12.1"


def check():
    """Returns the ale-py version, raising if it is not the pinned one."""
    if ale_py.__version__ != PINNED_ALE:
        raise RuntimeError(f"ale-py {ale_py.__version__} is installed, groundrl needs {PINNED_ALE}")
    return ale_py.__version__


def make(repeat_action_probability, max_frames):
    """An ALE with frame skip 1 (groundrl repeats frames itself, to modify RAM before each)."""
    ale_py.ALEInterface.setLoggerMode(ale_py.LoggerMode.Error)
    ale = ale_py.ALEInterface()
    ale.setFloat("repeat_action_probability", float(repeat_action_probability))
    ale.setInt("frame_skip", 1)
    ale.setInt("max_num_frames_per_episode", int(max_frames))
    return ale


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


def snapshot(ale):
    """The complete ALE state, its random generator included (sticky actions draw from it), as
    bytes; the episode and total frame counters are part of it."""
    return bytes(ale.cloneState(include_rng=True).serialize())


def restore(ale, state):
    """Restores a state of `snapshot`. ale-py's own errors here are untranslated C++ exceptions,
    so they are replaced by one that says what was wrong."""
    try:
        ale.restoreState(ale_py.ALEState(bytes(state)))
    except Exception as e:
        raise ValueError(f"not a complete ALE state of the loaded ROM ({len(state)} bytes; ale-py: {e})") from None
    return None
