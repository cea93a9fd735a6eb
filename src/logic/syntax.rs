//! Abstract syntax of logic programs, source positions, the error type, and
//! the canonical text form.
//!
//! The [`Display`](fmt::Display) implementations print the canonical form:
//! one statement per line, each ended by `.`, with type declarations first,
//! then predicate declarations, then clauses. Printing a parsed program and
//! parsing the text again gives the same tree up to spans (see
//! [`ProgramAst::without_spans`]).

use std::fmt;

/// A position in a source file: 1-based line and column.
///
/// Columns count characters (not bytes); a tab counts as one column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Span {
    /// 1-based line number.
    pub line: usize,
    /// 1-based column number, in characters.
    pub col: usize,
}

impl Span {
    /// The span at `line`, `col`.
    pub const fn new(line: usize, col: usize) -> Self {
        Self { line, col }
    }

    /// The very start of a file (`1:1`), used for whole-program errors.
    pub const START: Span = Span::new(1, 1);
}

impl fmt::Display for Span {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

/// A syntax or type error in a logic program.
///
/// Displays as `{file}:{line}:{col}: {message}`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{}:{}: {message}", .span.line, .span.col)]
pub struct LogicError {
    /// The file name the program was loaded under.
    pub file: String,
    /// Where the offending token starts.
    pub span: Span,
    /// What went wrong, without the position prefix.
    pub message: String,
}

impl LogicError {
    /// An error in `file` at `span`.
    pub fn new(file: impl Into<String>, span: Span, message: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            span,
            message: message.into(),
        }
    }
}

/// A lowercase name (type, predicate or constant) or a variable name, with
/// its position.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ident {
    /// The name as written.
    pub name: String,
    /// Position of the name.
    pub span: Span,
}

impl Ident {
    /// A name at `span`.
    pub fn new(name: impl Into<String>, span: Span) -> Self {
        Self {
            name: name.into(),
            span,
        }
    }
}

impl fmt::Display for Ident {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)
    }
}

/// An argument of an atom.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Term {
    /// A constant: a lowercase name such as `player` or `ladder3`.
    Const(Ident),
    /// A variable: a name starting with an uppercase letter such as `Ladder`.
    Var(Ident),
}

impl Term {
    /// The constant's or variable's name and position.
    pub fn ident(&self) -> &Ident {
        match self {
            Term::Const(ident) | Term::Var(ident) => ident,
        }
    }

    /// The name as written.
    pub fn name(&self) -> &str {
        &self.ident().name
    }

    /// Position of the term.
    pub fn span(&self) -> Span {
        self.ident().span
    }

    /// Whether the term is a variable.
    pub fn is_var(&self) -> bool {
        matches!(self, Term::Var(_))
    }
}

impl fmt::Display for Term {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A predicate applied to terms, e.g. `on_ladder(player, Ladder)`.
///
/// A nullary atom may be written `up_ladder` or `up_ladder()`; both give an
/// atom with no arguments, printed as `up_ladder()`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Atom {
    /// Predicate name.
    pub predicate: String,
    /// Arguments, in order.
    pub args: Vec<Term>,
    /// Position of the predicate name.
    pub span: Span,
}

impl fmt::Display for Atom {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}(", self.predicate)?;
        write_joined(f, &self.args, ", ")?;
        f.write_str(")")
    }
}

/// A union type declaration: `type enemy = shark | submarine.`
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeDecl {
    /// The declared type name.
    pub name: Ident,
    /// Member type names, in order.
    pub members: Vec<Ident>,
    /// Position of the `type` keyword.
    pub span: Span,
}

impl fmt::Display for TypeDecl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "type {} = ", self.name)?;
        write_joined(f, &self.members, " | ")?;
        f.write_str(".")
    }
}

/// A predicate declaration: `pred on_ladder(player, ladder).`
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PredDecl {
    /// The predicate name.
    pub name: Ident,
    /// Argument type names, in order (object types, unions or `state`).
    pub arg_types: Vec<Ident>,
    /// Position of the `pred` keyword.
    pub span: Span,
}

impl fmt::Display for PredDecl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "pred {}(", self.name)?;
        write_joined(f, &self.arg_types, ", ")?;
        f.write_str(").")
    }
}

/// A rule `[weight ::] head :- body_1, ..., body_n` with at least one body atom.
#[derive(Debug, Clone, PartialEq)]
pub struct Clause {
    /// Optional initial weight written before `::`.
    pub weight: Option<f64>,
    /// The head atom.
    pub head: Atom,
    /// The body atoms (conjunction), never empty.
    pub body: Vec<Atom>,
    /// Position of the first token (the weight, or else the head).
    pub span: Span,
}

impl Clause {
    /// The rule without weight and period, e.g.
    /// `up_ladder() :- on_ladder(player, Ladder)`.
    pub fn rule_text(&self) -> String {
        let body: Vec<String> = self.body.iter().map(ToString::to_string).collect();
        format!("{} :- {}", self.head, body.join(", "))
    }
}

impl fmt::Display for Clause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(weight) = self.weight {
            write!(f, "{weight} :: ")?;
        }
        write!(f, "{}.", self.rule_text())
    }
}

/// A parsed, unchecked program: the statements of one file grouped by kind,
/// each group in source order.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramAst {
    /// The file name used in error messages.
    pub file: String,
    /// Union type declarations.
    pub types: Vec<TypeDecl>,
    /// Predicate declarations.
    pub preds: Vec<PredDecl>,
    /// Clauses.
    pub clauses: Vec<Clause>,
}

impl ProgramAst {
    /// A copy with every span set to the default (`0:0`), for comparing
    /// programs by structure only.
    pub fn without_spans(&self) -> ProgramAst {
        let ident = |i: &Ident| Ident::new(i.name.clone(), Span::default());
        let term = |t: &Term| match t {
            Term::Const(i) => Term::Const(ident(i)),
            Term::Var(i) => Term::Var(ident(i)),
        };
        let atom = |a: &Atom| Atom {
            predicate: a.predicate.clone(),
            args: a.args.iter().map(term).collect(),
            span: Span::default(),
        };
        ProgramAst {
            file: self.file.clone(),
            types: self
                .types
                .iter()
                .map(|t| TypeDecl {
                    name: ident(&t.name),
                    members: t.members.iter().map(ident).collect(),
                    span: Span::default(),
                })
                .collect(),
            preds: self
                .preds
                .iter()
                .map(|p| PredDecl {
                    name: ident(&p.name),
                    arg_types: p.arg_types.iter().map(ident).collect(),
                    span: Span::default(),
                })
                .collect(),
            clauses: self
                .clauses
                .iter()
                .map(|c| Clause {
                    weight: c.weight,
                    head: atom(&c.head),
                    body: c.body.iter().map(atom).collect(),
                    span: Span::default(),
                })
                .collect(),
        }
    }
}

impl fmt::Display for ProgramAst {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for decl in &self.types {
            writeln!(f, "{decl}")?;
        }
        for decl in &self.preds {
            writeln!(f, "{decl}")?;
        }
        for clause in &self.clauses {
            writeln!(f, "{clause}")?;
        }
        Ok(())
    }
}

/// Writes `items` separated by `sep`.
fn write_joined<T: fmt::Display>(
    f: &mut fmt::Formatter<'_>,
    items: &[T],
    sep: &str,
) -> fmt::Result {
    for (i, item) in items.iter().enumerate() {
        if i > 0 {
            f.write_str(sep)?;
        }
        write!(f, "{item}")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(name: &str) -> Ident {
        Ident::new(name, Span::new(1, 1))
    }

    fn atom(predicate: &str, args: Vec<Term>) -> Atom {
        Atom {
            predicate: predicate.into(),
            args,
            span: Span::new(1, 1),
        }
    }

    #[test]
    fn error_display_has_position_prefix() {
        let err = LogicError::new(
            "rules/policy.lp",
            Span::new(3, 14),
            "unexpected character '@'",
        );
        assert_eq!(
            err.to_string(),
            "rules/policy.lp:3:14: unexpected character '@'"
        );
    }

    #[test]
    fn declarations_print_canonically() {
        let ty = TypeDecl {
            name: id("enemy"),
            members: vec![id("shark"), id("submarine")],
            span: Span::START,
        };
        assert_eq!(ty.to_string(), "type enemy = shark | submarine.");
        let pred = PredDecl {
            name: id("on_ladder"),
            arg_types: vec![id("player"), id("ladder")],
            span: Span::START,
        };
        assert_eq!(pred.to_string(), "pred on_ladder(player, ladder).");
        let nullary = PredDecl {
            name: id("up_ladder"),
            arg_types: vec![],
            span: Span::START,
        };
        assert_eq!(nullary.to_string(), "pred up_ladder().");
    }

    #[test]
    fn clauses_print_canonically() {
        let mut clause = Clause {
            weight: Some(0.5),
            head: atom("neural_agent", vec![]),
            body: vec![atom(
                "close_by_monkey",
                vec![Term::Const(id("player")), Term::Var(id("Monkey"))],
            )],
            span: Span::START,
        };
        assert_eq!(
            clause.to_string(),
            "0.5 :: neural_agent() :- close_by_monkey(player, Monkey)."
        );
        assert_eq!(
            clause.rule_text(),
            "neural_agent() :- close_by_monkey(player, Monkey)"
        );
        clause.weight = None;
        clause.body.push(atom("far", vec![]));
        assert_eq!(
            clause.to_string(),
            "neural_agent() :- close_by_monkey(player, Monkey), far()."
        );
    }

    #[test]
    fn program_prints_types_then_preds_then_clauses() {
        let program = ProgramAst {
            file: "p.lp".into(),
            types: vec![TypeDecl {
                name: id("enemy"),
                members: vec![id("shark")],
                span: Span::new(3, 1),
            }],
            preds: vec![PredDecl {
                name: id("p"),
                arg_types: vec![id("enemy")],
                span: Span::new(1, 1),
            }],
            clauses: vec![Clause {
                weight: Some(1.0),
                head: atom("up", vec![]),
                body: vec![atom("p", vec![Term::Var(id("E"))])],
                span: Span::new(2, 1),
            }],
        };
        assert_eq!(
            program.to_string(),
            "type enemy = shark.\npred p(enemy).\n1 :: up() :- p(E).\n"
        );
    }

    #[test]
    fn without_spans_erases_every_position() {
        let a = ProgramAst {
            file: "p.lp".into(),
            types: vec![],
            preds: vec![],
            clauses: vec![Clause {
                weight: None,
                head: atom("up", vec![]),
                body: vec![atom("p", vec![Term::Var(id("E"))])],
                span: Span::new(2, 1),
            }],
        };
        let mut b = a.clone();
        b.clauses[0].span = Span::new(7, 7);
        b.clauses[0].body[0].args[0] = Term::Var(Ident::new("E", Span::new(9, 9)));
        assert_ne!(a, b);
        assert_eq!(a.without_spans(), b.without_spans());
    }
}
