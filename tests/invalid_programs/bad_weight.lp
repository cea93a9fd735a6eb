# expect: invalid weight '1.2.3'
# at: 4:1
pred on_ladder(player, ladder).
1.2.3 :: up_ladder() :- on_ladder(player, Ladder)
