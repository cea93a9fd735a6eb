# Kangaroo policy program of the thesis (Fig. 4.3). The spatial predicates are learned.
pred on_ladder(player, ladder).
pred left_of_ladder(player, ladder).
pred right_of_ladder(player, ladder).

up_ladder()    :- on_ladder(player, Ladder)
left_ladder()  :- right_of_ladder(player, Ladder)
right_ladder() :- left_of_ladder(player, Ladder)
