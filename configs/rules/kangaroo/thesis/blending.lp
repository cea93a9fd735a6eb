# Kangaroo blending program of the thesis (Fig. 4.3). `Z` is the whole object-centric state.
pred close_by_monkey(player, monkey).
pred close_by_throwncoconut(player, thrown_coconut).
pred nothing_around(state).

neural_agent() :- close_by_monkey(player, Monkey)
neural_agent() :- close_by_throwncoconut(player, ThrownCoconut)
logic_agent()  :- nothing_around(Z)
