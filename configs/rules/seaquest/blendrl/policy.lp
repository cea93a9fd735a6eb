# BlendRL's default Seaquest actor program (in/envs/seaquest/logic/default/clauses.txt),
# written in our syntax.
pred oxygen_low(oxygen_bar).
pred full_divers(state).
pred not_full_divers(state).
pred visible_diver(diver).
pred right_of_diver(player, diver).
pred left_of_diver(player, diver).
pred deeper_than_diver(player, diver).
pred higher_than_diver(player, diver).

up_air()         :- oxygen_low(B).
up_rescue()      :- full_divers(X).
left_to_diver()  :- right_of_diver(P, D), visible_diver(D), not_full_divers(X).
right_to_diver() :- left_of_diver(P, D), visible_diver(D), not_full_divers(X).
up_to_diver()    :- deeper_than_diver(P, D), visible_diver(D), not_full_divers(X).
down_to_diver()  :- higher_than_diver(P, D), visible_diver(D), not_full_divers(X).
