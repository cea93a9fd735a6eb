# expect: argument 1 of 'nothing_around' is of type state, which has no constants
# at: 5:33
# kind: blending
pred nothing_around(state).
logic_agent() :- nothing_around(player)
neural_agent() :- nothing_around(Z)
