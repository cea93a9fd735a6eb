# expect: predicate 'on_ladder' is already declared as 'on_ladder(player, ladder)' at 3:1
# at: 5:6
pred on_ladder(player, ladder).
pred on_ladder(player, ladder).
pred on_ladder(ladder, player).
up_ladder() :- on_ladder(player, Ladder)
