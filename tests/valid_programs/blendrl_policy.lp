# BlendRL-style policy: two body atoms, a multi-line clause, an intensional helper
# kind: policy
# env: kangaroo
pred on_ladder(player, ladder).
pred same_level_ladder(player, ladder).
pred reachable(player, ladder).
reachable(P, L) :- same_level_ladder(P, L).
up_ladder() :- on_ladder(P, L),
               reachable(P, L).
