# Seaquest blending program with a union type and weights
# kind: blending
# env: seaquest
type enemy = shark | submarine.
pred close_by_enemy(player, enemy).
pred close_by_missile(player, enemy_missile).
pred visible_diver(diver).
pred full_divers(state).
pred oxygen_low(oxygen_bar).
1.0 :: neural_agent() :- close_by_enemy(player, Enemy).
0.2 :: neural_agent() :- close_by_missile(player, M).
logic_agent() :- visible_diver(Diver).
logic_agent() :- full_divers(Z).
logic_agent() :- oxygen_low(OxygenBar).
