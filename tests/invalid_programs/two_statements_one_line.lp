# expect: expected ',', '.' or end of line after a body atom, found 'left_ladder'
# at: 4:42
pred on_ladder(player, ladder).
up_ladder() :- on_ladder(player, Ladder) left_ladder() :- on_ladder(player, Ladder)
