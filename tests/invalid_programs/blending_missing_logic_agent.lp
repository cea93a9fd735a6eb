# expect: blending program has no 'logic_agent' clause
# at: 1:1
# kind: blending
pred close_by_monkey(player, monkey).
neural_agent() :- close_by_monkey(player, Monkey)
