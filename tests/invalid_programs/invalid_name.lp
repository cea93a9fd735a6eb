# expect: invalid name 'onLadder'
# at: 4:16
pred on_ladder(player, ladder).
up_ladder() :- onLadder(player, Ladder)
