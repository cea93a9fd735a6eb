# expect: variable 'L' has no type: it occurs only in the head
# at: 5:14
pred on_ladder(player, ladder).
pred reachable(player, ladder).
reachable(P, L) :- on_ladder(P, Ladder)
up_ladder() :- reachable(player, Ladder)
