# expect: expected ':-' after the head of a clause, found 'on_ladder'
# at: 4:13
pred on_ladder(player, ladder).
up_ladder() on_ladder(player, Ladder)
