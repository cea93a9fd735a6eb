# Seaquest policy program of the thesis (Fig. 4.3). The spatial predicates are learned.
pred full_divers(state).          # all 6 divers collected
pred oxygen_low(oxygen_bar).
pred deeper_than_diver(player, diver).
pred higher_than_diver(player, diver).
pred right_of_diver(player, diver).
pred left_of_diver(player, diver).

up_rescue()    :- full_divers(Z)
up_air()       :- oxygen_low(OxygenBar)
up_diver()     :- deeper_than_diver(player, Diver)
down_diver()   :- higher_than_diver(player, Diver)
left_diver()   :- right_of_diver(player, Diver)
right_diver()  :- left_of_diver(player, Diver)
