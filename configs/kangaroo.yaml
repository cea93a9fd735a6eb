# Kangaroo (thesis Sections 4.2 and 5.1). Object layout: OCAtari 2.2.1 in "ram" mode, hud off
# (reference/atari-objects.md §3.1); rows of the state tensor follow this order, so E = 40.
game: kangaroo
scene: { width: 160, height: 210 }
objects:
  - { category: Player, max: 1, feature: orientation }
  - { category: Child, max: 1 }
  - { category: Monkey, max: 4 }
  - { category: FallingCoconut, max: 1 }
  - { category: ThrownCoconut, max: 3 }
  - { category: Fruit, max: 3 }
  - { category: Bell, max: 1 }
  - { category: Ladder, max: 6 }
  - { category: Platform, max: 20 }
programs:
  # The thesis' programs (Fig. 4.3). BlendRL's: rules/kangaroo/blendrl/{policy,blending}.lp
  policy: rules/kangaroo/thesis/policy.lp
  blending: rules/kangaroo/thesis/blending.lp
# learned: MLP f_ψ over normalised offsets (Eq. 4.5, Table 5.3); handcrafted: BlendRL's
# function (reference/blendrl.md §3); exact: computed from the state; {proxy: FILE}: a proxy
# grid used directly as the valuation (the LLM rows of Table 5.4).
valuations:
  on_ladder: learned
  left_of_ladder: learned
  right_of_ladder: learned
  close_by_monkey: learned
  close_by_throwncoconut: learned
  same_level_ladder: handcrafted   # only BlendRL's rule set uses it
  nothing_around: exact
valuation_mlp: { hidden: [64, 32] }
reasoning: { gamma: 0.01, steps: 2, tnorm: product, tconorm: logsumexp }
clause_weights:
  policy: { init: 10.0, learnable: false }    # fixed in stage 1 (Section 5.1.3)
  blending: { init: 10.0, learnable: true }
aligner: { grid: 49, c_ca: 0.3, gamma_ca: 1.0 }
