# Kangaroo policy program (thesis Fig. 4.3)
# kind: policy
# env: kangaroo
pred on_ladder(player, ladder).
pred left_of_ladder(player, ladder).
pred right_of_ladder(player, ladder).

up_ladder()    :- on_ladder(player, Ladder)
left_ladder()  :- right_of_ladder(player, Ladder)
right_ladder() :- left_of_ladder(player, Ladder)
