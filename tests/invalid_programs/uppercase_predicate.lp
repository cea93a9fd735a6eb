# expect: expected a predicate name, found 'Ladder'
# at: 4:16
pred on_ladder(player, ladder).
up_ladder() :- Ladder(player)
