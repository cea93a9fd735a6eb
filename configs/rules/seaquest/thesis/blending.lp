# Seaquest blending program of the thesis (Fig. 4.3). An enemy is a shark or a submarine.
type enemy = shark | submarine.
pred close_by_enemy(player, enemy).
pred close_by_missile(player, enemy_missile).
pred visible_diver(diver).
pred full_divers(state).
pred oxygen_low(oxygen_bar).

neural_agent() :- close_by_enemy(player, Enemy)
neural_agent() :- close_by_missile(player, Missile)
logic_agent()  :- visible_diver(Diver)
logic_agent()  :- full_divers(Z)
logic_agent()  :- oxygen_low(OxygenBar)
