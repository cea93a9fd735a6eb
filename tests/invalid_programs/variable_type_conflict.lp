# expect: variable 'X' is used as ladder at 5:34 and as monkey here
# at: 6:40
pred on_ladder(player, ladder).
pred close_by_monkey(player, monkey).
up_ladder() :- on_ladder(player, X),
               close_by_monkey(player, X)
