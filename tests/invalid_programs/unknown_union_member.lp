# expect: unknown type 'sharks'; known types: player, shark, submarine, diver, enemy_missile, surface_submarine, player_missile, oxygen_bar, collected_diver, enemy, state
# at: 4:14
# env: seaquest
type enemy = sharks | submarine.
pred close_by_enemy(player, enemy).
up :- close_by_enemy(player, Enemy)
