# expect: expected ')' or ',' after argument, found '.'
# at: 4:35
pred on_ladder(player, ladder).
up_ladder() :- on_ladder(player, L.
