"""Steps per second (4 frames each, random actions) of one bare ALE in plain Python, with no
object extraction or modifications: the hardware's own scaling is measured by running two of
these side by side (README, "Environment speed"). Run with the provisioned Python:

    PY=~/.cache/groundrl/venv-py3.11-ale-py0.12.1-numpy1.26.4/bin/python
    $PY tools/bench_bare_ale.py; ($PY tools/bench_bare_ale.py & $PY tools/bench_bare_ale.py; wait)
"""

import time, ale_py, ale_py.roms, random
ale_py.ALEInterface.setLoggerMode(ale_py.LoggerMode.Error)
ale = ale_py.ALEInterface(); ale.setInt("frame_skip",1); ale.setFloat("repeat_action_probability",0.25)
ale.loadROM(str(ale_py.roms.get_rom_path("kangaroo"))); acts = ale.getLegalActionSet(); r = random.Random(0)
t=time.perf_counter(); n=20000
for i in range(n):
    a = acts[r.randrange(18)]
    for _ in range(4): ale.act(a)
    if ale.game_over(): ale.reset_game()
print(round(n/(time.perf_counter()-t)))
