# expect: aligner.proxies.on_ladderr: no program uses this predicate
game: kangaroo
objects:
  - { category: Player, max: 1, feature: orientation, size: [8, 24] }
  - { category: Monkey, max: 4, size: [6, 15] }
  - { category: ThrownCoconut, max: 3, size: [2, 3] }
  - { category: Ladder, max: 6, size: [8, 35] }
programs: { policy: ../../configs/rules/kangaroo/thesis/policy.lp, blending: ../../configs/rules/kangaroo/thesis/blending.lp }
valuations: { on_ladder: learned, left_of_ladder: learned, right_of_ladder: learned, close_by_monkey: learned, close_by_throwncoconut: learned }
aligner:
  proxies:
    on_ladderr: { primitive: on }
