# BlendRL's default Seaquest blender program, in our syntax. BlendRL declares the enemy and
# missile arguments over types that have no constants, so its neural_agent clauses are never
# grounded (blendrl.md §9.1); here they range over sharks and submarines, and enemy missiles.
type enemy = shark | submarine.
pred close_by_enemy(player, enemy).
pred close_by_missile(player, enemy_missile).
pred visible_diver(diver).
pred oxygen_low(oxygen_bar).
pred full_divers(state).

neural_agent() :- close_by_enemy(P, E).
neural_agent() :- close_by_missile(P, M).
logic_agent()  :- visible_diver(D).
logic_agent()  :- oxygen_low(B).
logic_agent()  :- full_divers(X).
