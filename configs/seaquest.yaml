# Seaquest (thesis Sections 4.2 and 5.1). Object layout: OCAtari 2.2.1 in "ram" mode, hud off
# (reference/atari-objects.md §4.1), E = 42 as in Table 5.2.
game: seaquest
scene: { width: 160, height: 210 }
# size: OCAtari's [w, h] in points (atari-objects.md §4.2), used by primitive proxies.
objects:
  - { category: Player, max: 1, feature: orientation, size: [16, 11] }
  - { category: Shark, max: 12, size: [8, 7] }
  - { category: Submarine, max: 12, size: [8, 11] }
  - { category: Diver, max: 4, size: [8, 11] }
  - { category: EnemyMissile, max: 4, size: [6, 4] }
  - { category: SurfaceSubmarine, max: 1, size: [8, 11] }
  - { category: PlayerMissile, max: 1, size: [8, 1] }
  - { category: OxygenBar, max: 1, feature: value, size: [63, 5] }  # full bar; w = min(oxygen, 63)
  - { category: CollectedDiver, max: 6, size: [8, 9] }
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
# Concept aligner (Eq. 4.7–4.9). proxies: per learned predicate a primitive (Section 4.2.3 (2);
# offsets are first argument minus second, sizes from `objects`; `enemy` = shark | submarine
# takes the larger size) or {file: GRID.json}; or a folder of <predicate>.json grids.
aligner:
  grid: 49
  c_ca: 0.3
  gamma_ca: 1.0
  proxies:
    # The submarine moves freely in Seaquest: the directions are half-planes (no same-level test).
    left_of_diver: { primitive: left_of, aligned: false }
    right_of_diver: { primitive: right_of, aligned: false }
    higher_than_diver: { primitive: above, aligned: false }
    deeper_than_diver: { primitive: below, aligned: false }
    # Enemies and missiles move fast: close is within 36 points between the boxes (about the
    # 48 points between centres of BlendRL's valuation), not the default one object length (16).
    close_by_enemy: { primitive: close_by, distance: 36 }
    close_by_missile: { primitive: close_by, distance: 36 }
# PPO (Section 5.1.2; blendrl.md §6 where the thesis is silent). 32 envs × 128 steps, 4 minibatches.
ppo: { envs: 32, steps: 128, minibatches: 4, epochs: 10, gamma: 0.99, gae_lambda: 0.95, clip: 0.1, vf_coef: 0.5, ent_coef: 0.01, blend_ent_coef: 0.01, max_grad_norm: 0.5, lr: 2.5e-4, seed: 0 }
# The two stages of Section 5.1.3.
stage1:
  actor: logic                  # β fixed at 0: no neural forward or backward
  total_steps: 10000000
  env:
    modifications: [disable_enemies]                  # sharks, submarines and their torpedoes
    reward: { shaped: { goal: 1.0, points: 0.0 } }    # goal-only: surfacing with six divers
    max_episode_steps: 3000
    action_repeat: 4
  freeze: []
stage2:
  actor: hybrid
  total_steps: 60000000
  env:
    reward: { shaped: { goal: 20.0, points: 1.0 } }
    frames: {}
    noop_max: 30
    fire_reset: true
    episodic_life: true
  freeze: [valuations, logic_actor]
  load: [valuations, logic_actor]
