% Layout variations: '%' comments, bare nullary atoms, statements sharing a
% line, continuation lines, signed and exponent weights, tabs.
# kind: policy
# env: kangaroo
type danger =
    monkey |
    thrown_coconut |
    falling_coconut.
pred close_by(player, danger).   pred on_platform(player,
                                                  platform).
pred safe().
safe :- on_platform(player, platform1). safe() :- on_platform(player, Platform)
-2.5e-1 ::
	left_escape :- close_by(player, Danger), safe
1e-3 :: noop :-
    safe(),   # trailing comment after a comma
    on_platform(player, platform20)
fire :- close_by(player, monkey2). fire :- close_by(player, thrown_coconut3)
