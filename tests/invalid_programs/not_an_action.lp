# expect: head 'jump_ladder' is not an action: its name must start with one of noop, fire, up, right, left, down,
# at: 4:1
pred on_ladder(player, ladder).
jump_ladder() :- on_ladder(player, Ladder)
