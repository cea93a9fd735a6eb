//! Every file in `tests/invalid_programs/` must fail to load with the error
//! its header describes:
//!
//! ```text
//! # expect: <substring of the message>
//! # at: <line>:<col>
//! # kind: policy | blending      (optional, default policy)
//! # env: kangaroo | seaquest     (optional, default kangaroo)
//! ```

mod common;

use groundrl::logic::load_program;

#[test]
fn invalid_programs_fail_with_the_expected_error() {
    let files = common::program_files("invalid_programs");
    assert!(files.len() >= 14, "only {} invalid programs", files.len());
    for (name, source) in files {
        let expected = common::header(&source, "expect")
            .unwrap_or_else(|| panic!("{name}: missing '# expect:' header"));
        assert!(
            source.starts_with("# expect:"),
            "{name}: the first line must be '# expect: ...'"
        );
        let at = common::header(&source, "at")
            .unwrap_or_else(|| panic!("{name}: missing '# at:' header"));
        let env = common::env_of(&source);
        let kind = common::kind_of(&source);
        let error = match load_program(&name, &source, &env, &kind) {
            Ok(program) => panic!("{name}: loaded without error: {program:#?}"),
            Err(error) => error.to_string(),
        };
        let prefix = format!("{name}:{at}: ");
        assert!(
            error.starts_with(&prefix),
            "{name}: error {error:?} does not start with {prefix:?}"
        );
        assert!(
            error.contains(expected),
            "{name}: error {error:?} does not contain {expected:?}"
        );
    }
}
