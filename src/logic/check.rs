//! Type checking of parsed programs against the object types of an
//! environment, producing a resolved [`Program`].
//!
//! Checking runs in this order, stopping at the first error: union type
//! declarations, predicate declarations, clause heads (building the predicate
//! table), each clause's atoms and variables, recursion, and finally the rules
//! of the [`ProgramKind`] (action heads or blending heads).

use std::collections::{HashMap, HashSet};

use super::parser::parse_program;
use super::syntax::{Atom, Clause, LogicError, ProgramAst, Span, Term};

/// The 18 actions of the Arcade Learning Environment, lowercase, in ALE order.
pub const ALE_ACTIONS: [&str; 18] = [
    "noop",
    "fire",
    "up",
    "right",
    "left",
    "down",
    "upright",
    "upleft",
    "downright",
    "downleft",
    "upfire",
    "rightfire",
    "leftfire",
    "downfire",
    "uprightfire",
    "upleftfire",
    "downrightfire",
    "downleftfire",
];

/// Name of the builtin type of the whole object-centric state.
pub const STATE_TYPE: &str = "state";

/// The only constant in the domain of [`STATE_TYPE`] (it cannot be written in
/// a program).
pub const STATE_CONSTANT: &str = "state";

/// One object type of the object layout, with its constants in row order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObjectType {
    /// Type name, e.g. `ladder`.
    pub name: String,
    /// Constant names, e.g. `ladder1`, ..., `ladder6`.
    pub constants: Vec<String>,
}

impl ObjectType {
    /// A type with the given constants.
    pub fn new(
        name: impl Into<String>,
        constants: impl IntoIterator<Item = impl Into<String>>,
    ) -> Self {
        Self {
            name: name.into(),
            constants: constants.into_iter().map(Into::into).collect(),
        }
    }

    /// A type with `count` numbered constants `{name}1`, ..., `{name}{count}`,
    /// or the single constant `{name}` when `count` is 1.
    pub fn numbered(name: impl Into<String>, count: usize) -> Self {
        let name = name.into();
        let constants = if count == 1 {
            vec![name.clone()]
        } else {
            (1..=count).map(|i| format!("{name}{i}")).collect()
        };
        Self { name, constants }
    }
}

/// The types a program may use: the object layout's types (the builtin
/// `state` type is always present and has no nameable constant).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct TypeEnv {
    /// Object types in layout order.
    pub object_types: Vec<ObjectType>,
}

impl TypeEnv {
    /// An environment with the given object types.
    pub fn new(object_types: Vec<ObjectType>) -> Self {
        Self { object_types }
    }

    /// The object type called `name`.
    pub fn object_type(&self, name: &str) -> Option<&ObjectType> {
        self.object_types.iter().find(|t| t.name == name)
    }

    /// The name of the (first) object type listing `constant`.
    pub fn type_of_constant(&self, constant: &str) -> Option<&str> {
        self.object_types
            .iter()
            .find(|t| t.constants.iter().any(|c| c == constant))
            .map(|t| t.name.as_str())
    }
}

/// What a program is for, which fixes the rules its heads follow.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ProgramKind {
    /// Every head that no body uses is an action; its name up to the first
    /// '_' (or the whole name) must be one of `actions` (lowercase names).
    Policy {
        /// Allowed action names, e.g. [`ALE_ACTIONS`] or a game's subset.
        actions: Vec<String>,
    },
    /// Heads must be exactly `neural_agent` and/or `logic_agent`, both must
    /// occur, both nullary.
    Blending,
}

impl ProgramKind {
    /// A policy kind allowing all 18 [`ALE_ACTIONS`].
    pub fn ale_policy() -> Self {
        ProgramKind::Policy {
            actions: ALE_ACTIONS.iter().map(|a| a.to_string()).collect(),
        }
    }
}

/// Whether a predicate is defined by clauses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PredicateKind {
    /// Never a head: its truth values come from the valuation functions.
    Extensional,
    /// Appears in some clause head.
    Intensional,
}

/// A predicate of a checked program.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Predicate {
    /// Predicate name.
    pub name: String,
    /// Argument type names (object types, unions or `state`).
    pub arg_types: Vec<String>,
    /// Extensional or intensional.
    pub kind: PredicateKind,
    /// The `pred` declaration, or for an implicitly declared nullary head
    /// its first occurrence as a head.
    pub span: Span,
}

/// A checked term.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CheckedTerm {
    /// A constant with the object type that lists it (a member type where the
    /// argument is a union).
    Const {
        /// Constant name.
        name: String,
        /// Object type of the constant.
        type_name: String,
    },
    /// A variable: index into [`CheckedClause::variables`].
    Var(usize),
}

/// A checked atom.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckedAtom {
    /// Index into [`Program::predicates`].
    pub predicate: usize,
    /// Arguments, in order.
    pub args: Vec<CheckedTerm>,
}

/// A checked clause.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedClause {
    /// Initial weight written before `::`, if any.
    pub weight: Option<f64>,
    /// Head atom.
    pub head: CheckedAtom,
    /// Body atoms, never empty.
    pub body: Vec<CheckedAtom>,
    /// Variables in first-occurrence order (head first, then body left to
    /// right), each with its resolved type name.
    pub variables: Vec<(String, String)>,
    /// Position of the clause's first token.
    pub span: Span,
}

/// A type-checked program.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    /// File name the program was loaded under.
    pub file: String,
    /// Union types declared in the file, resolved to their object member
    /// types (name -> members), in declaration order.
    pub unions: Vec<(String, Vec<String>)>,
    /// All predicates (declared and implicitly declared nullary heads) in
    /// first-appearance order (declaration, or first use as a head).
    pub predicates: Vec<Predicate>,
    /// Clauses in source order.
    pub clauses: Vec<CheckedClause>,
    /// Action (or blending) heads in order of first appearance as clause
    /// heads.
    pub heads: Vec<String>,
}

impl Program {
    /// Canonical text of clause `i`, e.g.
    /// `up_ladder() :- on_ladder(player, Ladder)` (no weight, no period),
    /// used as a label in UIs.
    ///
    /// # Panics
    ///
    /// If `i` is not a clause index.
    pub fn clause_text(&self, i: usize) -> String {
        let clause = &self.clauses[i];
        let body: Vec<String> = clause
            .body
            .iter()
            .map(|a| self.atom_text(clause, a))
            .collect();
        format!(
            "{} :- {}",
            self.atom_text(clause, &clause.head),
            body.join(", ")
        )
    }

    /// Canonical text of `atom`, an atom of `clause`.
    fn atom_text(&self, clause: &CheckedClause, atom: &CheckedAtom) -> String {
        let args: Vec<&str> = atom
            .args
            .iter()
            .map(|t| match t {
                CheckedTerm::Const { name, .. } => name.as_str(),
                CheckedTerm::Var(v) => clause.variables[*v].0.as_str(),
            })
            .collect();
        format!(
            "{}({})",
            self.predicates[atom.predicate].name,
            args.join(", ")
        )
    }

    /// Index of the predicate called `name`.
    pub fn predicate_index(&self, name: &str) -> Option<usize> {
        self.predicates.iter().position(|p| p.name == name)
    }

    /// Domain of a type name: an object type gives its constants; a union of
    /// this program gives the concatenation of its members' constants in
    /// member order; `state` gives `["state"]`. Unknown names give an empty
    /// domain.
    pub fn domain(&self, env: &TypeEnv, type_name: &str) -> Vec<String> {
        if type_name == STATE_TYPE {
            return vec![STATE_CONSTANT.to_string()];
        }
        if let Some(object) = env.object_type(type_name) {
            return object.constants.clone();
        }
        self.unions
            .iter()
            .find(|(name, _)| name == type_name)
            .map(|(_, members)| {
                members
                    .iter()
                    .filter_map(|m| env.object_type(m))
                    .flat_map(|t| t.constants.iter().cloned())
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// Parses and checks a program: [`parse_program`] then [`check_program`].
pub fn load_program(
    file: &str,
    source: &str,
    env: &TypeEnv,
    kind: &ProgramKind,
) -> Result<Program, LogicError> {
    let ast = parse_program(file, source)?;
    check_program(&ast, env, kind)
}

/// Type checks a parsed program against `env` under the rules of `kind`.
///
/// Errors carry the position of the offending token and the file name of
/// `ast`.
pub fn check_program(
    ast: &ProgramAst,
    env: &TypeEnv,
    kind: &ProgramKind,
) -> Result<Program, LogicError> {
    let mut checker = Checker {
        file: &ast.file,
        env,
        union_names: Vec::new(),
        unions: Vec::new(),
        predicates: Vec::new(),
        index: HashMap::new(),
    };
    checker.check_unions(ast)?;
    checker.check_pred_decls(ast)?;
    if ast.clauses.is_empty() {
        return Err(checker.error(Span::START, "program has no clauses"));
    }
    checker.collect_heads(ast)?;
    let clauses = ast
        .clauses
        .iter()
        .map(|clause| checker.check_clause(clause))
        .collect::<Result<Vec<_>, _>>()?;
    checker.check_recursion(ast, &clauses)?;
    let heads = checker.check_kind(ast, &clauses, kind)?;
    Ok(Program {
        file: ast.file.clone(),
        unions: checker
            .unions
            .into_iter()
            .map(|(name, members, _)| (name, members))
            .collect(),
        predicates: checker.predicates,
        clauses,
        heads,
    })
}

/// State of one checking run.
struct Checker<'a> {
    file: &'a str,
    env: &'a TypeEnv,
    /// Every union name declared in the file, deduplicated, in order (used to
    /// list known types).
    union_names: Vec<String>,
    /// Resolved unions with the span of their declaration.
    unions: Vec<(String, Vec<String>, Span)>,
    /// The predicate table, in first-appearance order once heads are
    /// collected.
    predicates: Vec<Predicate>,
    /// Predicate name -> index into `predicates`.
    index: HashMap<String, usize>,
}

impl Checker<'_> {
    fn error(&self, span: Span, message: impl Into<String>) -> LogicError {
        LogicError::new(self.file, span, message)
    }

    /// Whether `name` is an object type, a union of this file, or `state`.
    fn is_known_type(&self, name: &str) -> bool {
        name == STATE_TYPE
            || self.env.object_type(name).is_some()
            || self.union_names.iter().any(|u| u == name)
    }

    /// `unknown type 'x'; known types: ...` (object types, unions, `state`).
    fn unknown_type(&self, name: &str, span: Span) -> LogicError {
        let known: Vec<&str> = self
            .env
            .object_types
            .iter()
            .map(|t| t.name.as_str())
            .chain(self.union_names.iter().map(String::as_str))
            .chain([STATE_TYPE])
            .collect();
        self.error(
            span,
            format!("unknown type '{name}'; known types: {}", known.join(", ")),
        )
    }

    /// Object member types of union `name`, if it is a union of this file.
    fn union_members(&self, name: &str) -> Option<&[String]> {
        self.unions
            .iter()
            .find(|(u, _, _)| u == name)
            .map(|(_, members, _)| members.as_slice())
    }

    /// Constants of type `name` (object type or union), for messages.
    fn constants_of(&self, name: &str) -> Vec<&str> {
        if let Some(object) = self.env.object_type(name) {
            return object.constants.iter().map(String::as_str).collect();
        }
        self.union_members(name)
            .unwrap_or_default()
            .iter()
            .filter_map(|m| self.env.object_type(m))
            .flat_map(|t| t.constants.iter().map(String::as_str))
            .collect()
    }

    /// Resolves `type` declarations into `self.unions`.
    fn check_unions(&mut self, ast: &ProgramAst) -> Result<(), LogicError> {
        for decl in &ast.types {
            if !self.union_names.contains(&decl.name.name) {
                self.union_names.push(decl.name.name.clone());
            }
        }
        for decl in &ast.types {
            let name = &decl.name.name;
            if name == STATE_TYPE {
                return Err(self.error(
                    decl.name.span,
                    "'state' is a builtin type and cannot be redeclared",
                ));
            }
            if self.env.object_type(name).is_some() {
                return Err(self.error(
                    decl.name.span,
                    format!("type '{name}' is an object type and cannot be redeclared"),
                ));
            }
            let mut members: Vec<String> = Vec::new();
            for member in &decl.members {
                let m = &member.name;
                if self.env.object_type(m).is_none() {
                    return Err(if self.is_known_type(m) {
                        self.error(
                            member.span,
                            format!(
                                "union member '{m}' must be an object type, not a union or 'state'"
                            ),
                        )
                    } else {
                        self.unknown_type(m, member.span)
                    });
                }
                if members.contains(m) {
                    return Err(self.error(
                        member.span,
                        format!("type '{m}' appears twice in union '{name}'"),
                    ));
                }
                members.push(m.clone());
            }
            match self.unions.iter().find(|(u, _, _)| u == name) {
                Some((_, existing, span)) if *existing != members => {
                    return Err(self.error(
                        decl.name.span,
                        format!(
                            "type '{name}' is already declared as '{}' at {span}",
                            existing.join(" | ")
                        ),
                    ));
                }
                Some(_) => {}
                None => self.unions.push((name.clone(), members, decl.span)),
            }
        }
        Ok(())
    }

    /// Adds `pred` declarations to the predicate table.
    fn check_pred_decls(&mut self, ast: &ProgramAst) -> Result<(), LogicError> {
        for decl in &ast.preds {
            for ty in &decl.arg_types {
                if !self.is_known_type(&ty.name) {
                    return Err(self.unknown_type(&ty.name, ty.span));
                }
            }
            let arg_types: Vec<String> = decl.arg_types.iter().map(|t| t.name.clone()).collect();
            let name = &decl.name.name;
            if let Some(&i) = self.index.get(name) {
                let existing = &self.predicates[i];
                if existing.arg_types != arg_types {
                    return Err(self.error(
                        decl.name.span,
                        format!(
                            "predicate '{name}' is already declared as '{name}({})' at {}",
                            existing.arg_types.join(", "),
                            existing.span
                        ),
                    ));
                }
                continue;
            }
            self.push_predicate(Predicate {
                name: name.clone(),
                arg_types,
                kind: PredicateKind::Extensional,
                span: decl.span,
            });
        }
        Ok(())
    }

    fn push_predicate(&mut self, predicate: Predicate) {
        self.index
            .insert(predicate.name.clone(), self.predicates.len());
        self.predicates.push(predicate);
    }

    /// Marks head predicates intensional and declares nullary heads
    /// implicitly, then orders the table by first appearance.
    fn collect_heads(&mut self, ast: &ProgramAst) -> Result<(), LogicError> {
        for clause in &ast.clauses {
            let head = &clause.head;
            if let Some(&i) = self.index.get(&head.predicate) {
                self.predicates[i].kind = PredicateKind::Intensional;
            } else if head.args.is_empty() {
                self.push_predicate(Predicate {
                    name: head.predicate.clone(),
                    arg_types: Vec::new(),
                    kind: PredicateKind::Intensional,
                    span: head.span,
                });
            } else {
                return Err(self.error(
                    head.span,
                    format!(
                        "head '{}' has arguments but no 'pred' declaration",
                        head.predicate
                    ),
                ));
            }
        }
        self.predicates.sort_by_key(|p| p.span);
        self.index = self
            .predicates
            .iter()
            .enumerate()
            .map(|(i, p)| (p.name.clone(), i))
            .collect();
        Ok(())
    }

    /// Checks one clause's atoms and variables.
    fn check_clause(&self, clause: &Clause) -> Result<CheckedClause, LogicError> {
        let mut vars = Variables::default();
        let head = self.check_atom(&clause.head, &mut vars)?;
        let body = clause
            .body
            .iter()
            .map(|atom| self.check_atom(atom, &mut vars))
            .collect::<Result<Vec<_>, _>>()?;
        let body_vars: HashSet<&str> = clause
            .body
            .iter()
            .flat_map(|a| a.args.iter())
            .filter(|t| t.is_var())
            .map(Term::name)
            .collect();
        if let Some(term) = clause
            .head
            .args
            .iter()
            .find(|t| t.is_var() && !body_vars.contains(t.name()))
        {
            return Err(self.error(
                term.span(),
                format!(
                    "variable '{}' has no type: it occurs only in the head",
                    term.name()
                ),
            ));
        }
        Ok(CheckedClause {
            weight: clause.weight,
            head,
            body,
            variables: vars
                .list
                .into_iter()
                .map(|(name, ty, _)| (name, ty))
                .collect(),
            span: clause.span,
        })
    }

    /// Resolves an atom's predicate and checks its arguments.
    fn check_atom(&self, atom: &Atom, vars: &mut Variables) -> Result<CheckedAtom, LogicError> {
        let predicate = match self.index.get(&atom.predicate) {
            Some(&i) => i,
            None => return Err(self.unknown_predicate(atom)),
        };
        let pred = &self.predicates[predicate];
        if atom.args.len() != pred.arg_types.len() {
            let takes = match pred.arg_types.len() {
                0 => "no arguments".to_string(),
                1 => format!("1 argument ({})", pred.arg_types[0]),
                n => format!("{n} arguments ({})", pred.arg_types.join(", ")),
            };
            return Err(self.error(
                atom.span,
                format!("'{}' takes {takes}, found {}", pred.name, atom.args.len()),
            ));
        }
        let mut args = Vec::with_capacity(atom.args.len());
        for (position, (term, expected)) in atom.args.iter().zip(&pred.arg_types).enumerate() {
            args.push(match term {
                Term::Const(c) => {
                    self.check_constant(&pred.name, position + 1, &c.name, expected, c.span)?
                }
                Term::Var(v) => {
                    CheckedTerm::Var(self.check_variable(&v.name, expected, v.span, vars)?)
                }
            });
        }
        Ok(CheckedAtom { predicate, args })
    }

    /// `unknown predicate 'x'; known predicates: ...` with a suggestion.
    fn unknown_predicate(&self, atom: &Atom) -> LogicError {
        let mut known: Vec<&str> = self.predicates.iter().map(|p| p.name.as_str()).collect();
        known.sort_unstable();
        let mut message = format!(
            "unknown predicate '{}'; known predicates: {}",
            atom.predicate,
            known.join(", ")
        );
        let closest = known
            .iter()
            .map(|k| (edit_distance(&atom.predicate, k), *k))
            .filter(|(d, _)| *d <= 2)
            .min_by_key(|(d, _)| *d);
        if let Some((_, suggestion)) = closest {
            message.push_str(&format!(" (did you mean '{suggestion}'?)"));
        }
        self.error(atom.span, message)
    }

    /// Checks constant `name` at 1-based argument `position` of `pred`,
    /// whose declared type is `expected`.
    fn check_constant(
        &self,
        pred: &str,
        position: usize,
        name: &str,
        expected: &str,
        span: Span,
    ) -> Result<CheckedTerm, LogicError> {
        if expected == STATE_TYPE {
            return Err(self.error(
                span,
                format!(
                    "argument {position} of '{pred}' is of type state, which has no constants; \
                     use a variable (such as 'Z') instead of '{name}'"
                ),
            ));
        }
        let Some(actual) = self.env.type_of_constant(name) else {
            return Err(self.error(
                span,
                format!(
                    "unknown constant '{name}'; constants of type {expected}: {}",
                    self.constants_of(expected).join(", ")
                ),
            ));
        };
        let fits = actual == expected
            || self
                .union_members(expected)
                .is_some_and(|m| m.iter().any(|m| m == actual));
        if !fits {
            return Err(self.error(
                span,
                format!("argument {position} of '{pred}' must be of type {expected}, but '{name}' is of type {actual}"),
            ));
        }
        Ok(CheckedTerm::Const {
            name: name.to_string(),
            type_name: actual.to_string(),
        })
    }

    /// Types an occurrence of variable `name` at a position of type
    /// `expected`; returns its index.
    fn check_variable(
        &self,
        name: &str,
        expected: &str,
        span: Span,
        vars: &mut Variables,
    ) -> Result<usize, LogicError> {
        let snake = snake_case(name);
        if self.is_known_type(&snake) && snake != expected {
            return Err(self.error(
                span,
                format!("variable '{name}' names type {snake} but is used as {expected}"),
            ));
        }
        if let Some(i) = vars.list.iter().position(|(v, _, _)| v == name) {
            let (_, ty, first) = &vars.list[i];
            if ty != expected {
                return Err(self.error(
                    span,
                    format!("variable '{name}' is used as {ty} at {first} and as {expected} here"),
                ));
            }
            return Ok(i);
        }
        vars.list
            .push((name.to_string(), expected.to_string(), span));
        Ok(vars.list.len() - 1)
    }

    /// Rejects predicates that depend on themselves.
    fn check_recursion(
        &self,
        ast: &ProgramAst,
        clauses: &[CheckedClause],
    ) -> Result<(), LogicError> {
        // edges[p] = (body predicate, span of the body atom) for clauses of p.
        let mut edges: Vec<Vec<(usize, Span)>> = vec![Vec::new(); self.predicates.len()];
        for (clause, source) in clauses.iter().zip(&ast.clauses) {
            for (atom, atom_source) in clause.body.iter().zip(&source.body) {
                edges[clause.head.predicate].push((atom.predicate, atom_source.span));
            }
        }
        #[derive(Clone, Copy, PartialEq)]
        enum Mark {
            New,
            Active,
            Done,
        }
        fn visit(
            p: usize,
            edges: &[Vec<(usize, Span)>],
            marks: &mut [Mark],
        ) -> Result<(), (usize, Span)> {
            marks[p] = Mark::Active;
            for &(q, span) in &edges[p] {
                match marks[q] {
                    Mark::Active => return Err((q, span)),
                    Mark::New => visit(q, edges, marks)?,
                    Mark::Done => {}
                }
            }
            marks[p] = Mark::Done;
            Ok(())
        }
        let mut marks = vec![Mark::New; self.predicates.len()];
        for p in 0..self.predicates.len() {
            if marks[p] == Mark::New {
                visit(p, &edges, &mut marks).map_err(|(q, span)| {
                    self.error(
                        span,
                        format!(
                            "recursive predicate '{}' is not supported",
                            self.predicates[q].name
                        ),
                    )
                })?;
            }
        }
        Ok(())
    }

    /// Applies the head rules of `kind`; returns the action or blending
    /// heads in order of first appearance.
    fn check_kind(
        &self,
        ast: &ProgramAst,
        clauses: &[CheckedClause],
        kind: &ProgramKind,
    ) -> Result<Vec<String>, LogicError> {
        let mut heads: Vec<String> = Vec::new();
        match kind {
            ProgramKind::Policy { actions } => {
                let used: HashSet<usize> = clauses
                    .iter()
                    .flat_map(|c| c.body.iter().map(|a| a.predicate))
                    .collect();
                for (clause, source) in clauses.iter().zip(&ast.clauses) {
                    if used.contains(&clause.head.predicate) {
                        continue;
                    }
                    let pred = &self.predicates[clause.head.predicate];
                    let prefix = pred.name.split('_').next().unwrap_or_default();
                    if !actions.iter().any(|a| a == prefix) {
                        return Err(self.error(
                            source.head.span,
                            format!(
                                "head '{}' is not an action: its name must start with one of {} \
                                 followed by '_' or end",
                                pred.name,
                                actions.join(", ")
                            ),
                        ));
                    }
                    if !pred.arg_types.is_empty() {
                        return Err(self.error(
                            source.head.span,
                            format!("action head '{}' must have no arguments", pred.name),
                        ));
                    }
                    if !heads.contains(&pred.name) {
                        heads.push(pred.name.clone());
                    }
                }
                if heads.is_empty() {
                    return Err(self.error(Span::START, "policy program has no action clause"));
                }
            }
            ProgramKind::Blending => {
                const BLENDING_HEADS: [&str; 2] = ["neural_agent", "logic_agent"];
                for (clause, source) in clauses.iter().zip(&ast.clauses) {
                    let pred = &self.predicates[clause.head.predicate];
                    if !BLENDING_HEADS.contains(&pred.name.as_str()) {
                        return Err(self.error(
                            source.head.span,
                            format!(
                                "blending heads must be 'neural_agent' or 'logic_agent', found '{}'",
                                pred.name
                            ),
                        ));
                    }
                    if !pred.arg_types.is_empty() {
                        return Err(self.error(
                            source.head.span,
                            format!("blending head '{}' must have no arguments", pred.name),
                        ));
                    }
                    if !heads.contains(&pred.name) {
                        heads.push(pred.name.clone());
                    }
                }
                for required in BLENDING_HEADS {
                    if !heads.iter().any(|h| h == required) {
                        return Err(self.error(
                            Span::START,
                            format!("blending program has no '{required}' clause"),
                        ));
                    }
                }
            }
        }
        Ok(heads)
    }
}

/// Variables of one clause: name, type and first occurrence, in order.
#[derive(Default)]
struct Variables {
    list: Vec<(String, String, Span)>,
}

/// `ThrownCoconut` -> `thrown_coconut`: lowercases, with `_` before each
/// uppercase letter after the first (unless one is already there).
fn snake_case(name: &str) -> String {
    let mut out = String::with_capacity(name.len() + 4);
    for (i, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 && !out.ends_with('_') {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

/// Levenshtein distance between `a` and `b`, over characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitute = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = substitute.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kangaroo() -> TypeEnv {
        TypeEnv::new(vec![
            ObjectType::numbered("player", 1),
            ObjectType::numbered("child", 1),
            ObjectType::numbered("monkey", 4),
            ObjectType::numbered("falling_coconut", 1),
            ObjectType::numbered("thrown_coconut", 3),
            ObjectType::numbered("fruit", 3),
            ObjectType::numbered("bell", 1),
            ObjectType::numbered("ladder", 6),
            ObjectType::numbered("platform", 20),
        ])
    }

    fn seaquest() -> TypeEnv {
        TypeEnv::new(vec![
            ObjectType::numbered("player", 1),
            ObjectType::numbered("shark", 12),
            ObjectType::numbered("submarine", 12),
            ObjectType::numbered("diver", 4),
            ObjectType::numbered("enemy_missile", 4),
            ObjectType::numbered("surface_submarine", 1),
            ObjectType::numbered("player_missile", 1),
            ObjectType::numbered("oxygen_bar", 1),
            ObjectType::numbered("collected_diver", 6),
        ])
    }

    const PREDS: &str = "pred on_ladder(player, ladder).\n\
                         pred close_by_monkey(player, monkey).\n\
                         pred nothing_around(state).\n";

    fn policy(source: &str) -> Result<Program, LogicError> {
        load_program(
            "p.lp",
            &format!("{PREDS}{source}"),
            &kangaroo(),
            &ProgramKind::ale_policy(),
        )
    }

    /// The error message (without file) of a kangaroo policy; `source` starts
    /// on line 4, after [`PREDS`].
    fn policy_err(source: &str) -> String {
        match policy(source) {
            Ok(p) => panic!("expected an error, got {p:#?}"),
            Err(e) => {
                assert!(e.to_string().starts_with("p.lp:"));
                format!("{}: {}", e.span, e.message)
            }
        }
    }

    fn blending_err(source: &str) -> String {
        match load_program("b.lp", source, &kangaroo(), &ProgramKind::Blending) {
            Ok(p) => panic!("expected an error, got {p:#?}"),
            Err(e) => format!("{}: {}", e.span, e.message),
        }
    }

    #[test]
    fn object_type_constructors() {
        assert_eq!(ObjectType::numbered("bell", 1).constants, vec!["bell"]);
        assert_eq!(
            ObjectType::numbered("fruit", 2).constants,
            vec!["fruit1", "fruit2"]
        );
        assert_eq!(ObjectType::new("a", ["x", "y"]).constants, vec!["x", "y"]);
        assert_eq!(kangaroo().type_of_constant("ladder6"), Some("ladder"));
        assert_eq!(kangaroo().type_of_constant("ladder7"), None);
    }

    #[test]
    fn checks_the_thesis_policy() -> Result<(), LogicError> {
        let program = policy(
            "up_ladder() :- on_ladder(player, Ladder)\n\
             0.5 :: left_ladder :- on_ladder(player, L), close_by_monkey(player, Monkey)\n\
             up_ladder() :- nothing_around(Z)\n",
        )?;
        assert_eq!(program.heads, vec!["up_ladder", "left_ladder"]);
        let names: Vec<&str> = program.predicates.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            vec![
                "on_ladder",
                "close_by_monkey",
                "nothing_around",
                "up_ladder",
                "left_ladder"
            ]
        );
        assert_eq!(program.predicates[0].kind, PredicateKind::Extensional);
        assert_eq!(program.predicates[3].kind, PredicateKind::Intensional);
        assert_eq!(program.predicates[3].span, Span::new(4, 1));
        let c = &program.clauses[1];
        assert_eq!(c.weight, Some(0.5));
        assert_eq!(c.span, Span::new(5, 1));
        assert_eq!(
            c.variables,
            vec![
                ("L".to_string(), "ladder".to_string()),
                ("Monkey".to_string(), "monkey".to_string())
            ]
        );
        assert_eq!(
            c.body[0].args,
            vec![
                CheckedTerm::Const {
                    name: "player".into(),
                    type_name: "player".into()
                },
                CheckedTerm::Var(0)
            ]
        );
        assert_eq!(
            program.clause_text(0),
            "up_ladder() :- on_ladder(player, Ladder)"
        );
        assert_eq!(
            program.clause_text(1),
            "left_ladder() :- on_ladder(player, L), close_by_monkey(player, Monkey)"
        );
        assert_eq!(
            program.clauses[2].variables,
            vec![("Z".to_string(), "state".to_string())]
        );
        Ok(())
    }

    #[test]
    fn predicates_are_in_first_appearance_order() -> Result<(), LogicError> {
        let source = "up :- far\nfar :- on(player, L)\npred on(player, ladder).\n";
        let program = load_program("p.lp", source, &kangaroo(), &ProgramKind::ale_policy())?;
        let names: Vec<&str> = program.predicates.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, vec!["up", "far", "on"]);
        assert_eq!(program.heads, vec!["up"]);
        assert_eq!(program.predicate_index("on"), Some(2));
        Ok(())
    }

    #[test]
    fn helpers_with_arguments_and_unions() -> Result<(), LogicError> {
        let source = "type enemy = shark | submarine.\n\
                      type enemy = shark | submarine.\n\
                      pred close(player, enemy).\n\
                      pred close(player, enemy).\n\
                      pred danger(enemy).\n\
                      danger(E) :- close(player, E).\n\
                      fire_at :- danger(shark3).\n\
                      down :- danger(Enemy), close(player, submarine1).\n";
        let env = seaquest();
        let program = load_program("s.lp", source, &env, &ProgramKind::ale_policy())?;
        assert_eq!(
            program.unions,
            vec![(
                "enemy".to_string(),
                vec!["shark".to_string(), "submarine".to_string()]
            )]
        );
        assert_eq!(program.heads, vec!["fire_at", "down"]);
        assert_eq!(program.predicates.len(), 4);
        assert_eq!(
            program.clauses[1].body[0].args[0],
            CheckedTerm::Const {
                name: "shark3".into(),
                type_name: "shark".into()
            }
        );
        let domain = program.domain(&env, "enemy");
        assert_eq!(domain.len(), 24);
        assert_eq!(domain[0], "shark1");
        assert_eq!(domain[12], "submarine1");
        assert_eq!(
            program.domain(&env, "diver"),
            vec!["diver1", "diver2", "diver3", "diver4"]
        );
        assert_eq!(program.domain(&env, "state"), vec!["state"]);
        assert!(program.domain(&env, "nothing").is_empty());
        Ok(())
    }

    #[test]
    fn unknown_types() {
        assert_eq!(
            policy_err("pred p(ladders).\nup :- p(L)"),
            "4:8: unknown type 'ladders'; known types: player, child, monkey, falling_coconut, \
             thrown_coconut, fruit, bell, ladder, platform, state"
        );
        assert_eq!(
            policy_err("type foe = monkey.\ntype bad = monkey | bananas.\nup :- p(L)"),
            "5:21: unknown type 'bananas'; known types: player, child, monkey, falling_coconut, \
             thrown_coconut, fruit, bell, ladder, platform, foe, bad, state"
        );
        assert_eq!(
            policy_err("type foe = monkey | state.\nup :- p(L)"),
            "4:21: union member 'state' must be an object type, not a union or 'state'"
        );
        assert_eq!(
            policy_err("type foe = monkey | monkey.\nup :- p(L)"),
            "4:21: type 'monkey' appears twice in union 'foe'"
        );
        assert_eq!(
            policy_err("type ladder = monkey.\nup :- p(L)"),
            "4:6: type 'ladder' is an object type and cannot be redeclared"
        );
        assert_eq!(
            policy_err("type state = monkey.\nup :- p(L)"),
            "4:6: 'state' is a builtin type and cannot be redeclared"
        );
    }

    #[test]
    fn duplicate_declarations() {
        assert_eq!(
            policy_err("pred on_ladder(player, monkey).\nup :- on_ladder(player, L)"),
            "4:6: predicate 'on_ladder' is already declared as 'on_ladder(player, ladder)' at 1:1"
        );
        assert_eq!(
            policy_err(
                "type foe = monkey.\ntype foe = fruit | monkey.\nup :- on_ladder(player, L)"
            ),
            "5:6: type 'foe' is already declared as 'monkey' at 4:1"
        );
    }

    #[test]
    fn empty_programs() {
        assert_eq!(policy_err(""), "1:1: program has no clauses");
        assert_eq!(blending_err("# nothing\n"), "1:1: program has no clauses");
    }

    #[test]
    fn unknown_predicates_and_arity() {
        assert_eq!(
            policy_err("up :- on_ladderr(player, L)"),
            "4:7: unknown predicate 'on_ladderr'; known predicates: close_by_monkey, nothing_around, \
             on_ladder, up (did you mean 'on_ladder'?)"
        );
        assert_eq!(
            policy_err("up :- zzz"),
            "4:7: unknown predicate 'zzz'; known predicates: close_by_monkey, nothing_around, on_ladder, up"
        );
        assert_eq!(
            policy_err("up :- on_ladder(player)"),
            "4:7: 'on_ladder' takes 2 arguments (player, ladder), found 1"
        );
        assert_eq!(
            policy_err("up :- nothing_around"),
            "4:7: 'nothing_around' takes 1 argument (state), found 0"
        );
        assert_eq!(
            policy_err("up :- far(X)\nfar :- nothing_around(Z)"),
            "4:7: 'far' takes no arguments, found 1"
        );
        assert_eq!(
            policy_err("foo(X) :- on_ladder(player, X)"),
            "4:1: head 'foo' has arguments but no 'pred' declaration"
        );
        assert_eq!(
            policy_err("on_ladder :- nothing_around(Z)"),
            "4:1: 'on_ladder' takes 2 arguments (player, ladder), found 0"
        );
    }

    #[test]
    fn constants() {
        assert_eq!(
            policy_err("up :- on_ladder(player, ladder9)"),
            "4:25: unknown constant 'ladder9'; constants of type ladder: ladder1, ladder2, ladder3, \
             ladder4, ladder5, ladder6"
        );
        assert_eq!(
            policy_err("up :- on_ladder(player, monkey1)"),
            "4:25: argument 2 of 'on_ladder' must be of type ladder, but 'monkey1' is of type monkey"
        );
        assert_eq!(
            policy_err("up :- nothing_around(player)"),
            "4:22: argument 1 of 'nothing_around' is of type state, which has no constants; \
             use a variable (such as 'Z') instead of 'player'"
        );
        let env = seaquest();
        let source = "type enemy = shark | submarine.\npred close(enemy).\nup :- close(diver1)\n";
        let err = load_program("s.lp", source, &env, &ProgramKind::ale_policy()).map(|_| ());
        assert_eq!(
            err.map_err(|e| e.to_string()),
            Err("s.lp:3:13: argument 1 of 'close' must be of type enemy, but 'diver1' is of type diver".to_string())
        );
        let source = "type enemy = shark.\npred close(enemy).\nup :- close(shark13)\n";
        let err = load_program("s.lp", source, &env, &ProgramKind::ale_policy()).map(|_| ());
        assert!(
            err.is_err_and(|e| e.message.starts_with(
                "unknown constant 'shark13'; constants of type enemy: shark1, shark2,"
            ))
        );
    }

    #[test]
    fn variables() {
        assert_eq!(
            policy_err("up :- on_ladder(player, X), close_by_monkey(player, X)"),
            "4:53: variable 'X' is used as ladder at 4:25 and as monkey here"
        );
        assert_eq!(
            policy_err("up :- on_ladder(player, Monkey)"),
            "4:25: variable 'Monkey' names type monkey but is used as ladder"
        );
        assert_eq!(
            policy_err("up :- on_ladder(State, L)"),
            "4:17: variable 'State' names type state but is used as player"
        );
        assert_eq!(
            policy_err(
                "pred reach(player, ladder).\nreach(P, L) :- on_ladder(P, Ladder)\nup :- reach(player, L)"
            ),
            "5:10: variable 'L' has no type: it occurs only in the head"
        );
        assert_eq!(
            policy_err(
                "pred reach(player, ladder).\nreach(P, L) :- close_by_monkey(P, L)\nup :- reach(player, L)"
            ),
            "5:35: variable 'L' is used as ladder at 5:10 and as monkey here"
        );
    }

    #[test]
    fn snake_case_conversion() {
        assert_eq!(snake_case("ThrownCoconut"), "thrown_coconut");
        assert_eq!(snake_case("Ladder"), "ladder");
        assert_eq!(snake_case("OxygenBar"), "oxygen_bar");
        assert_eq!(snake_case("Z"), "z");
        assert_eq!(snake_case("Thrown_Coconut"), "thrown_coconut");
        assert_eq!(snake_case("Ladder2"), "ladder2");
    }

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance("on_ladderr", "on_ladder"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("same", "same"), 0);
    }

    #[test]
    fn recursion_is_rejected() {
        assert_eq!(
            policy_err("up :- up"),
            "4:7: recursive predicate 'up' is not supported"
        );
        assert_eq!(
            policy_err("up :- a\na :- b\nb :- nothing_around(Z), a"),
            "6:25: recursive predicate 'a' is not supported"
        );
    }

    #[test]
    fn policy_heads_must_be_nullary_actions() {
        assert_eq!(
            policy_err("jump_ladder :- nothing_around(Z)"),
            format!(
                "4:1: head 'jump_ladder' is not an action: its name must start with one of {} \
                 followed by '_' or end",
                ALE_ACTIONS.join(", ")
            )
        );
        assert_eq!(
            policy_err("pred up_to(player).\nup_to(player) :- nothing_around(Z)"),
            "5:1: action head 'up_to' must have no arguments"
        );
        // `upladder` is not `up` followed by '_' or the end.
        let kind = ProgramKind::Policy {
            actions: vec!["up".into(), "noop".into()],
        };
        let err = load_program(
            "p.lp",
            "upladder :- x\nx :- y\ny :- z\npred z().",
            &kangaroo(),
            &kind,
        );
        assert!(err.is_err_and(|e| e.message == "head 'upladder' is not an action: its name must \
                                                 start with one of up, noop followed by '_' or end"));
        let program = load_program(
            "p.lp",
            "noop :- x\nx :- y\ny :- z\npred z().",
            &kangaroo(),
            &kind,
        );
        assert!(program.is_ok_and(|p| p.heads == vec!["noop"]));
    }

    #[test]
    fn blending_rules() -> Result<(), LogicError> {
        let base = "pred close_by_monkey(player, monkey).\npred nothing_around(state).\n";
        let program = load_program(
            "b.lp",
            &format!(
                "{base}logic_agent :- nothing_around(Z)\nneural_agent() :- close_by_monkey(player, M)\n"
            ),
            &kangaroo(),
            &ProgramKind::Blending,
        )?;
        assert_eq!(program.heads, vec!["logic_agent", "neural_agent"]);
        assert_eq!(
            blending_err(&format!(
                "{base}neural_agent :- close_by_monkey(player, M)\nfoo :- nothing_around(Z)"
            )),
            "4:1: blending heads must be 'neural_agent' or 'logic_agent', found 'foo'"
        );
        assert_eq!(
            blending_err(&format!("{base}neural_agent :- close_by_monkey(player, M)")),
            "1:1: blending program has no 'logic_agent' clause"
        );
        assert_eq!(
            blending_err(&format!("{base}logic_agent :- close_by_monkey(player, M)")),
            "1:1: blending program has no 'neural_agent' clause"
        );
        assert_eq!(
            blending_err(&format!(
                "{base}pred neural_agent(player).\nneural_agent(P) :- close_by_monkey(P, M)\nlogic_agent :- nothing_around(Z)"
            )),
            "4:1: blending head 'neural_agent' must have no arguments"
        );
        Ok(())
    }

    #[test]
    fn errors_carry_the_file_name() {
        let err = load_program(
            "configs/rules/kangaroo/thesis/policy.lp",
            "up :- x",
            &kangaroo(),
            &ProgramKind::ale_policy(),
        );
        assert!(
            err.is_err_and(|e| e
                .to_string()
                .starts_with("configs/rules/kangaroo/thesis/policy.lp:1:7: unknown predicate 'x'"))
        );
    }
}
