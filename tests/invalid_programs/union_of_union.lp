# expect: union member 'fish' must be an object type
# at: 5:14
# env: seaquest
type fish = shark.
type enemy = fish | submarine.
