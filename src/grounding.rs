//! Grounding (Section 2.2.4, Eq. 2.21): every clause of a checked program is instantiated over
//! the typed objects of the layout, giving index tensors that the reasoner gathers from.
//!
//! Ground atoms are numbered predicate by predicate: first the extensional predicates (their
//! values come from valuation functions), then the intensional ones (their values are inferred).
//! Within a predicate, atoms enumerate the Cartesian product of the argument domains, first
//! argument slowest. A clause with head groundings H, body-only substitutions S and body length
//! L becomes one index list of H·S·L atom numbers, so the forward pass is one gather per clause.

use std::collections::BTreeMap;

use crate::layout::ObjectLayout;
use crate::logic::{CheckedAtom, CheckedTerm, Predicate, PredicateKind, Program};

/// The argument of a ground atom, as the valuation sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroundArg {
    /// One object: its row in the state tensor.
    Row(usize),
    /// The whole state (type `state`).
    State,
}

/// The ground atoms of one predicate.
#[derive(Debug, Clone)]
pub struct AtomBlock {
    /// Predicate name.
    pub name: String,
    /// Declared argument types.
    pub arg_types: Vec<String>,
    /// First atom number of the block.
    pub offset: usize,
    /// Atom arguments: `args[j][n]` is argument j of the block's n-th atom.
    pub args: Vec<Vec<GroundArg>>,
    /// Constants of each atom, for labels (`on_ladder(player, ladder2)`).
    pub labels: Vec<String>,
}

impl AtomBlock {
    /// Number of ground atoms of the predicate.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// Whether the predicate has no ground atom (an argument type without objects).
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }
}

/// One clause grounded over the layout.
#[derive(Debug, Clone)]
pub struct GroundClause {
    /// Index of the clause in the program.
    pub clause: usize,
    /// Index of the head predicate among the intensional blocks.
    pub head_block: usize,
    /// Atom numbers (global) of the H head groundings.
    pub head_atoms: Vec<usize>,
    /// Number S of body substitutions per head grounding.
    pub substitutions: usize,
    /// Body length L.
    pub body_len: usize,
    /// H·S·L atom numbers, laid out [H, S, L].
    pub body_index: Vec<u32>,
}

/// A program grounded over an object layout.
#[derive(Debug, Clone)]
pub struct GroundProgram {
    /// Extensional predicates' atoms, atom numbers 0..num_extensional.
    pub extensional: Vec<AtomBlock>,
    /// Intensional predicates' atoms, numbered after all extensional atoms.
    pub intensional: Vec<AtomBlock>,
    /// Grounded clauses, in program order.
    pub clauses: Vec<GroundClause>,
    /// Number of extensional atoms G_e.
    pub num_extensional: usize,
    /// Total number of atoms G.
    pub num_atoms: usize,
}

impl GroundProgram {
    /// Grounds a checked program over a layout.
    pub fn new(program: &Program, layout: &ObjectLayout) -> GroundProgram {
        let unions: BTreeMap<&str, &Vec<String>> =
            program.unions.iter().map(|(n, m)| (n.as_str(), m)).collect();
        let domain = |t: &str| -> Vec<(String, GroundArg)> { domain(layout, &unions, t) };

        let mut extensional = Vec::new();
        let mut intensional = Vec::new();
        let mut block_of = vec![(false, 0usize); program.predicates.len()];
        let mut offset = 0;
        for pass in [PredicateKind::Extensional, PredicateKind::Intensional] {
            for (i, p) in program.predicates.iter().enumerate() {
                if std::mem::discriminant(&p.kind) != std::mem::discriminant(&pass) {
                    continue;
                }
                let block = atom_block(p, offset, &domain);
                offset += block.len();
                if matches!(pass, PredicateKind::Extensional) {
                    block_of[i] = (false, extensional.len());
                    extensional.push(block);
                } else {
                    block_of[i] = (true, intensional.len());
                    intensional.push(block);
                }
            }
        }
        let num_extensional = extensional.iter().map(AtomBlock::len).sum();
        let num_atoms = offset;

        let block = |pred: usize| -> &AtomBlock {
            let (int, b) = block_of[pred];
            if int {
                &intensional[b]
            } else {
                &extensional[b]
            }
        };
        let mut clauses = Vec::with_capacity(program.clauses.len());
        for (ci, clause) in program.clauses.iter().enumerate() {
            let domains: Vec<Vec<(String, GroundArg)>> =
                clause.variables.iter().map(|(_, t)| domain(t)).collect();
            let head_vars = vars_of(std::slice::from_ref(&clause.head));
            let body_vars: Vec<usize> = (0..clause.variables.len()).filter(|v| !head_vars.contains(v)).collect();
            let head_assignments = assignments(&head_vars, &domains);
            let body_assignments = assignments(&body_vars, &domains);
            let mut head_atoms = Vec::with_capacity(head_assignments.len());
            let mut body_index =
                Vec::with_capacity(head_assignments.len() * body_assignments.len() * clause.body.len());
            let mut values = vec![0usize; clause.variables.len()];
            for ha in &head_assignments {
                for (&v, &x) in head_vars.iter().zip(ha) {
                    values[v] = x;
                }
                head_atoms.push(atom_number(block(clause.head.predicate), &clause.head, &values, &domains, &domain));
                for ba in &body_assignments {
                    for (&v, &x) in body_vars.iter().zip(ba) {
                        values[v] = x;
                    }
                    for atom in &clause.body {
                        body_index.push(atom_number(block(atom.predicate), atom, &values, &domains, &domain) as u32);
                    }
                }
            }
            clauses.push(GroundClause {
                clause: ci,
                head_block: block_of[clause.head.predicate].1,
                head_atoms,
                substitutions: body_assignments.len(),
                body_len: clause.body.len(),
                body_index,
            });
        }
        GroundProgram { extensional, intensional, clauses, num_extensional, num_atoms }
    }

    /// Number of ground rules (head groundings × substitutions) of clause `c`.
    pub fn groundings(&self, c: usize) -> usize {
        let g = &self.clauses[c];
        g.head_atoms.len() * g.substitutions
    }

    /// The block of an extensional predicate by name.
    pub fn extensional_block(&self, name: &str) -> Option<&AtomBlock> {
        self.extensional.iter().find(|b| b.name == name)
    }

    /// Label of atom number `g`.
    pub fn atom_label(&self, g: usize) -> Option<&str> {
        self.extensional
            .iter()
            .chain(&self.intensional)
            .find(|b| g >= b.offset && g < b.offset + b.len())
            .map(|b| b.labels[g - b.offset].as_str())
    }
}

/// The objects of a type: an object type's constants in row order, a union's members in member
/// order, or the single whole-state argument of type `state`.
pub fn domain(
    layout: &ObjectLayout,
    unions: &BTreeMap<&str, &Vec<String>>,
    type_name: &str,
) -> Vec<(String, GroundArg)> {
    if type_name == "state" {
        return vec![("Z".to_string(), GroundArg::State)];
    }
    if let Some(members) = unions.get(type_name) {
        return members.iter().flat_map(|m| domain(layout, unions, m)).collect();
    }
    match layout.category(type_name) {
        Some(c) => c.constants().into_iter().zip(c.rows().map(GroundArg::Row)).collect(),
        None => Vec::new(),
    }
}

fn atom_block(
    p: &Predicate,
    offset: usize,
    domain: &dyn Fn(&str) -> Vec<(String, GroundArg)>,
) -> AtomBlock {
    let domains: Vec<_> = p.arg_types.iter().map(|t| domain(t)).collect();
    let idx: Vec<usize> = (0..domains.len()).collect();
    let combos = assignments(&idx, &domains);
    let mut args = vec![Vec::with_capacity(combos.len()); domains.len()];
    let mut labels = Vec::with_capacity(combos.len());
    for combo in &combos {
        let mut names = Vec::with_capacity(combo.len());
        for (j, &x) in combo.iter().enumerate() {
            args[j].push(domains[j][x].1);
            names.push(domains[j][x].0.clone());
        }
        labels.push(format!("{}({})", p.name, names.join(", ")));
    }
    AtomBlock { name: p.name.clone(), arg_types: p.arg_types.clone(), offset, args, labels }
}

/// All assignments of positions in `domains[v]` to the variables `vars`, first variable slowest.
fn assignments<T>(vars: &[usize], domains: &[Vec<T>]) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::with_capacity(vars.len())];
    for &v in vars {
        let n = domains[v].len();
        out = out
            .into_iter()
            .flat_map(|prefix| {
                (0..n).map(move |x| {
                    let mut p = prefix.clone();
                    p.push(x);
                    p
                })
            })
            .collect();
    }
    out
}

fn vars_of(atoms: &[CheckedAtom]) -> Vec<usize> {
    let mut vars = Vec::new();
    for a in atoms {
        for t in &a.args {
            if let CheckedTerm::Var(v) = t {
                if !vars.contains(v) {
                    vars.push(*v);
                }
            }
        }
    }
    vars
}

/// Global atom number of `atom` under the variable values (positions in the variables' domains).
fn atom_number(
    block: &AtomBlock,
    atom: &CheckedAtom,
    values: &[usize],
    var_domains: &[Vec<(String, GroundArg)>],
    domain: &dyn Fn(&str) -> Vec<(String, GroundArg)>,
) -> usize {
    let mut index = 0;
    for (j, term) in atom.args.iter().enumerate() {
        let arg_domain = domain(&block.arg_types[j]);
        let name = match term {
            CheckedTerm::Var(v) => &var_domains[*v][values[*v]].0,
            CheckedTerm::Const { name, .. } => name,
        };
        // The checker guarantees the constant belongs to the argument's type.
        let pos = arg_domain.iter().position(|(n, _)| n == name).unwrap_or(0);
        index = index * arg_domain.len() + pos;
    }
    block.offset + index
}

impl Program {
    /// The extensional predicates (those no clause derives), in program order.
    pub fn extensional(&self) -> impl Iterator<Item = &Predicate> {
        self.predicates.iter().filter(|p| matches!(p.kind, PredicateKind::Extensional))
    }
}

/// What `groundrl logic check` reports about a program: its predicates and clauses with the
/// number of ground atoms and ground rules over the layout.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramSummary {
    /// The rule file.
    pub file: String,
    /// (name, argument types, extensional?, ground atoms).
    pub predicates: Vec<(String, Vec<String>, bool, usize)>,
    /// (clause text, weight if given, ground rules).
    pub clauses: Vec<(String, Option<f64>, usize)>,
}

impl ProgramSummary {
    /// Summarises a program grounded over a layout.
    pub fn new(program: &Program, layout: &ObjectLayout) -> ProgramSummary {
        let ground = GroundProgram::new(program, layout);
        let atoms = |name: &str| {
            ground.extensional.iter().chain(&ground.intensional).find(|b| b.name == name).map_or(0, AtomBlock::len)
        };
        ProgramSummary {
            file: program.file.clone(),
            predicates: program
                .predicates
                .iter()
                .map(|p| (p.name.clone(), p.arg_types.clone(), matches!(p.kind, PredicateKind::Extensional), atoms(&p.name)))
                .collect(),
            clauses: (0..program.clauses.len())
                .map(|i| (program.clause_text(i), program.clauses[i].weight, ground.groundings(i)))
                .collect(),
        }
    }
}

impl std::fmt::Display for ProgramSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{}: ok", self.file)?;
        writeln!(f, "  predicates:")?;
        for (name, types, ext, n) in &self.predicates {
            let kind = if *ext { "extensional" } else { "intensional" };
            writeln!(f, "    {name}({})  {kind}, {n} ground atoms", types.join(", "))?;
        }
        writeln!(f, "  clauses:")?;
        let total: usize = self.clauses.iter().map(|c| c.2).sum();
        for (text, w, n) in &self.clauses {
            let w = w.map(|w| format!("{w} :: ")).unwrap_or_default();
            writeln!(f, "    {w}{text}  ({n} groundings)")?;
        }
        write!(f, "  {} clauses, {total} groundings", self.clauses.len())
    }
}
