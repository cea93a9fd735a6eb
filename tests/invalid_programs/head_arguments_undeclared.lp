# expect: head 'near' has arguments but no 'pred' declaration
# at: 4:1
pred on_ladder(player, ladder).
near(P) :- on_ladder(P, Ladder)
up_ladder() :- near(player)
