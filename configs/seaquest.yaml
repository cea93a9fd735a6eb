# Seaquest (thesis Sections 4.2 and 5.1). Object layout: OCAtari 2.2.1 in "ram" mode, hud off
# (reference/atari-objects.md §4.1), E = 42 as in Table 5.2.
game: seaquest
scene: { width: 160, height: 210 }
objects:
  - { category: Player, max: 1, feature: orientation }
  - { category: Shark, max: 12 }
  - { category: Submarine, max: 12 }
  - { category: Diver, max: 4 }
  - { category: EnemyMissile, max: 4 }
  - { category: SurfaceSubmarine, max: 1 }
  - { category: PlayerMissile, max: 1 }
  - { category: OxygenBar, max: 1, feature: value }
  - { category: CollectedDiver, max: 6 }
programs:
  # The thesis' programs (Fig. 4.3). BlendRL's: rules/seaquest/blendrl/{policy,blending}.lp
  policy: rules/seaquest/thesis/policy.lp
  blending: rules/seaquest/thesis/blending.lp
valuations:
  left_of_diver: learned
  right_of_diver: learned
  higher_than_diver: learned
  deeper_than_diver: learned
  close_by_enemy: learned
  close_by_missile: learned
  visible_diver: exact
  full_divers: exact
  not_full_divers: exact
  oxygen_low: exact
valuation_mlp: { hidden: [64, 32] }
reasoning: { gamma: 0.01, steps: 2, tnorm: product, tconorm: logsumexp }
clause_weights:
  policy: { init: 10.0, learnable: false }
  blending: { init: 10.0, learnable: true }
aligner: { grid: 49, c_ca: 0.3, gamma_ca: 1.0 }
