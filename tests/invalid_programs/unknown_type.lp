# expect: unknown type 'ladders'; known types: player, child, monkey, falling_coconut, thrown_coconut, fruit, bell, ladder, platform, state
# at: 3:24
pred on_ladder(player, ladders).
up_ladder() :- on_ladder(player, Ladder)
