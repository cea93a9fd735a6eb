# expect: 'on_ladder' takes 2 arguments (player, ladder), found 1
# at: 4:16
pred on_ladder(player, ladder).
up_ladder() :- on_ladder(player)
