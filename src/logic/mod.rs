//! The rule language of BlendRL and the thesis (Fig. 4.3): typed
//! declarations and weighted Horn clauses over the objects of an
//! object-centric state, such as `up_ladder() :- on_ladder(player, Ladder)`.
//! Programs are parsed into a syntax tree ([`parse_program`]), printed in a
//! canonical form ([`ProgramAst`]'s `Display`), and type checked against the
//! object types of a game ([`check_program`]) into a resolved [`Program`].

pub mod check;
pub mod parser;
pub mod syntax;

pub use check::{
    ALE_ACTIONS, CheckedAtom, CheckedClause, CheckedTerm, ObjectType, Predicate, PredicateKind,
    Program, ProgramKind, STATE_CONSTANT, STATE_TYPE, TypeEnv, check_program, load_program,
};
pub use parser::parse_program;
pub use syntax::{Atom, Clause, Ident, LogicError, PredDecl, ProgramAst, Span, Term, TypeDecl};
