# expect: unknown predicate 'on_ladderr'; known predicates: on_ladder, up_ladder (did you mean 'on_ladder'?)
# at: 4:16
pred on_ladder(player, ladder).
up_ladder() :- on_ladderr(player, Ladder)
