# BlendRL's default Kangaroo actor program (in/envs/kangaroo/logic/default/clauses.txt),
# written in our syntax. Note that left_of_ladder and right_of_ladder already contain
# same_level_ladder, so the right/left bodies multiply it twice (blendrl.md §9.16).
pred on_ladder(player, ladder).
pred same_level_ladder(player, ladder).
pred left_of_ladder(player, ladder).
pred right_of_ladder(player, ladder).

up_ladder()    :- on_ladder(P, L), same_level_ladder(P, L).
right_ladder() :- left_of_ladder(P, L), same_level_ladder(P, L).
left_ladder()  :- right_of_ladder(P, L), same_level_ladder(P, L).
