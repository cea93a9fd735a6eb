# expect: blending heads must be 'neural_agent' or 'logic_agent', found 'up_ladder'
# at: 7:1
# kind: blending
pred close_by_monkey(player, monkey).
neural_agent() :- close_by_monkey(player, Monkey)
logic_agent() :- close_by_monkey(player, Monkey)
up_ladder() :- close_by_monkey(player, Monkey)
