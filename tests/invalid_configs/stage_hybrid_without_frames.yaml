# expect: stage2.env.frames
game: kangaroo
objects:
  - { category: Player, max: 1, feature: orientation }
  - { category: Monkey, max: 4 }
  - { category: ThrownCoconut, max: 3 }
  - { category: Ladder, max: 6 }
programs: { policy: ../../configs/rules/kangaroo/thesis/policy.lp, blending: ../../configs/rules/kangaroo/thesis/blending.lp }
valuations: { on_ladder: learned, left_of_ladder: learned, right_of_ladder: learned, close_by_monkey: learned, close_by_throwncoconut: learned }
stage2: { actor: hybrid, total_steps: 1000, env: {} }
