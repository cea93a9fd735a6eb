# expect: argument 2 of 'on_ladder' must be of type ladder, but 'monkey1' is of type monkey
# at: 4:34
pred on_ladder(player, ladder).
up_ladder() :- on_ladder(player, monkey1)
