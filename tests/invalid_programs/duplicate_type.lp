# expect: type 'enemy' is already declared as 'shark | submarine' at 4:1
# at: 5:6
# env: seaquest
type enemy = shark | submarine.
type enemy = submarine | shark.
