# expect: unexpected character '@'
# at: 4:34
pred on_ladder(player, ladder).
up_ladder() :- on_ladder(player, @)
