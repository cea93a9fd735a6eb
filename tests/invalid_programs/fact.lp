# expect: a clause needs a body: write 'head :- body'
# at: 4:1
pred on_ladder(player, ladder).
up_ladder().
