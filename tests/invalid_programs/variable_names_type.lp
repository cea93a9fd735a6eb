# expect: variable 'Monkey' names type monkey but is used as ladder
# at: 4:34
pred on_ladder(player, ladder).
up_ladder() :- on_ladder(player, Monkey)
