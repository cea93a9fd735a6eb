# expect: program has no clauses
# at: 1:1
pred on_ladder(player, ladder).
# only declarations and comments
