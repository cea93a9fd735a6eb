# expect: recursive predicate 'reachable' is not supported
# at: 6:37
pred on_ladder(player, ladder).
pred reachable(player, ladder).
up_ladder() :- reachable(player, Ladder)
reachable(P, L) :- on_ladder(P, L), reachable(P, L)
