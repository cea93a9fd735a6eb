//! Every file in `tests/valid_programs/` must parse and check, and printing
//! it canonically and parsing the text again must give the same program
//! (spans ignored).

mod common;

use groundrl::logic::{ProgramAst, check_program, parse_program};

fn parse(name: &str, source: &str) -> ProgramAst {
    parse_program(name, source).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn valid_programs_round_trip() {
    let files = common::program_files("valid_programs");
    assert!(files.len() >= 4, "only {} valid programs", files.len());
    for (name, source) in files {
        let env = common::env_of(&source);
        let kind = common::kind_of(&source);
        let ast = parse(&name, &source);
        let program = check_program(&ast, &env, &kind).unwrap_or_else(|e| panic!("{e}"));
        let printed = ast.to_string();
        let reparsed = parse(&name, &printed);
        assert_eq!(
            ast.without_spans(),
            reparsed.without_spans(),
            "{name}: printed as\n{printed}"
        );
        assert_eq!(
            reparsed.to_string(),
            printed,
            "{name}: printing is not stable"
        );
        let rechecked =
            check_program(&reparsed, &env, &kind).unwrap_or_else(|e| panic!("{name} printed: {e}"));
        assert_eq!(rechecked.clauses.len(), program.clauses.len());
        assert_eq!(rechecked.heads, program.heads);
        for i in 0..program.clauses.len() {
            assert_eq!(rechecked.clause_text(i), program.clause_text(i));
        }
    }
}

#[test]
fn thesis_kangaroo_policy_prints_canonically() {
    let source = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/valid_programs/kangaroo_policy.lp"
    ))
    .expect("readable");
    let ast = parse("kangaroo_policy.lp", &source);
    assert_eq!(
        ast.to_string(),
        "pred on_ladder(player, ladder).\n\
         pred left_of_ladder(player, ladder).\n\
         pred right_of_ladder(player, ladder).\n\
         up_ladder() :- on_ladder(player, Ladder).\n\
         left_ladder() :- right_of_ladder(player, Ladder).\n\
         right_ladder() :- left_of_ladder(player, Ladder).\n"
    );
    let program = check_program(&ast, &common::kangaroo_env(), &common::kind_of(&source))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        program.heads,
        vec!["up_ladder", "left_ladder", "right_ladder"]
    );
    assert_eq!(
        program.clause_text(0),
        "up_ladder() :- on_ladder(player, Ladder)"
    );
}

#[test]
fn seaquest_blending_prints_weights_canonically() {
    let source = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/valid_programs/seaquest_blending.lp"
    ))
    .expect("readable");
    let printed = parse("seaquest_blending.lp", &source).to_string();
    assert!(
        printed
            .starts_with("type enemy = shark | submarine.\npred close_by_enemy(player, enemy).\n")
    );
    assert!(printed.contains("\n1 :: neural_agent() :- close_by_enemy(player, Enemy).\n"));
    assert!(printed.contains("\n0.2 :: neural_agent() :- close_by_missile(player, M).\n"));
    assert!(printed.contains("\nlogic_agent() :- oxygen_low(OxygenBar).\n"));
}
