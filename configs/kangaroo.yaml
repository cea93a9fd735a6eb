# Kangaroo (thesis Sections 4.2 and 5.1). Object layout: OCAtari 2.2.1 in "ram" mode, hud off
# (reference/atari-objects.md §3.1); rows of the state tensor follow this order, so E = 40.
game: kangaroo
scene: { width: 160, height: 210 }
# size: OCAtari's [w, h] in points (atari-objects.md §3.2), used by primitive proxies.
objects:
  - { category: Player, max: 1, feature: orientation, size: [8, 24] }   # h 15–23 in some poses, 16 ducking
  - { category: Child, max: 1, size: [8, 15] }
  - { category: Monkey, max: 4, size: [6, 15] }
  - { category: FallingCoconut, max: 1, size: [2, 3] }
  - { category: ThrownCoconut, max: 3, size: [2, 3] }
  - { category: Fruit, max: 3, size: [8, 11] }     # 7×9 to 8×11 by kind; the largest
  - { category: Bell, max: 1, size: [6, 11] }
  - { category: Ladder, max: 6, size: [8, 35] }    # level 0; levels 1–2 have ladders 4–28 tall
  - { category: Platform, max: 20, size: [128, 4] } # level-0 floors; other platforms are 12–128 wide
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
# Concept aligner (Eq. 4.7–4.9). proxies: per learned predicate a primitive (Section 4.2.3 (2);
# offsets are first argument minus second, sizes from `objects`) or {file: GRID.json}; or a
# folder of <predicate>.json grids (e.g. LLM proxies).
aligner:
  grid: 49
  c_ca: 0.3
  gamma_ca: 1.0
  proxies:
    on_ladder: { primitive: on }                 # the player's box overlaps the ladder's
    left_of_ladder: { primitive: left_of }       # player left of the ladder, same level
    right_of_ladder: { primitive: right_of }
    close_by_monkey: { primitive: close_by }     # boxes at most 24 points apart (the player's height)
    close_by_throwncoconut: { primitive: close_by }
# PPO (Section 5.1.2; blendrl.md §6 where the thesis is silent). 32 envs × 128 steps, 4 minibatches.
ppo: { envs: 32, steps: 128, minibatches: 4, epochs: 10, gamma: 0.99, gae_lambda: 0.95, clip: 0.1, vf_coef: 0.5, ent_coef: 0.01, blend_ent_coef: 0.01, max_grad_norm: 0.5, lr: 2.5e-4, seed: 0 }
# The two stages of Section 5.1.3. In both, falling coconuts are off, the first level repeats
# and each episode starts on the middle or upper floor at random.
stage1:
  actor: logic                  # β fixed at 0: no neural forward or backward
  total_steps: 10000000
  env:
    modifications: [disable_monkeys, disable_thrown_coconut, disable_coconut, change_level_0, randomize_kangaroo_position]
    reward: { shaped: { goal: 1.0, points: 0.0 } }    # goal-only: reaching the child
    max_episode_steps: 3000
    action_repeat: 4
  freeze: []
stage2:
  actor: hybrid
  total_steps: 60000000
  env:
    modifications: [disable_coconut, change_level_0, randomize_kangaroo_position]
    reward: { shaped: { goal: 20.0, points: 1.0 } }
    frames: {}                  # 84×84 gray, max-pool, stack of 4
    noop_max: 30
    fire_reset: true
    episodic_life: true
  freeze: [valuations, logic_actor]   # the stage-1 logic actor, frozen
  load: [valuations, logic_actor]     # from the run given by --from
