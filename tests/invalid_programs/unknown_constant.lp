# expect: unknown constant 'ladder9'; constants of type ladder: ladder1, ladder2, ladder3, ladder4, ladder5, ladder6
# at: 4:34
pred on_ladder(player, ladder).
up_ladder() :- on_ladder(player, ladder9)
