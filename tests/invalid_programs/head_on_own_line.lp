# expect: a clause needs a body
# at: 5:1
# A line break right after the head ends the statement.
pred on_ladder(player, ladder).
up_ladder()
    :- on_ladder(player, Ladder)
