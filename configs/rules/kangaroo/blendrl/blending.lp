# BlendRL's default Kangaroo blender program (blender_clauses.txt), in our syntax.
pred close_by_monkey(player, monkey).
pred close_by_throwncoconut(player, thrown_coconut).
pred nothing_around(state).

neural_agent() :- close_by_monkey(P, M).
neural_agent() :- close_by_throwncoconut(P, TC).
logic_agent()  :- nothing_around(X).
