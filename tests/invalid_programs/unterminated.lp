# expect: unterminated statement at end of file
# at: 5:1
pred on_ladder(player, ladder).
up_ladder() :-
