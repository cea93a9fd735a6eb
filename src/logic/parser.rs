//! Tokenizer and recursive-descent parser for logic program files.
//!
//! Grammar (newline tokens are significant; `NL` is a line end):
//!
//! ```text
//! program   := { NL | statement }
//! statement := type_decl | pred_decl | clause
//! type_decl := 'type' name '=' name { '|' name } end
//! pred_decl := 'pred' name '(' [ name { ',' name } ] ')' end
//! clause    := [ NUMBER '::' ] atom ':-' atom { ',' atom } end
//! atom      := name [ '(' [ term { ',' term } ] ')' ]
//! term      := name | VARIABLE
//! end       := '.' | NL | end of file
//! ```
//!
//! Line ends are skipped right after `:-`, `,`, `(`, `|`, `=` and `::`
//! (where the statement is visibly incomplete) and anywhere inside
//! parentheses; elsewhere a line end terminates the statement. Comments start
//! with `#` or `%` and run to the end of the line.

use super::syntax::{Atom, Clause, Ident, LogicError, PredDecl, ProgramAst, Span, Term, TypeDecl};

/// Words that start declarations and so cannot name predicates or types.
const KEYWORDS: [&str; 2] = ["type", "pred"];

/// Parses the text of one program file.
///
/// `file` is only used in error messages (`{file}:{line}:{col}: ...`). The
/// result is not type checked; see [`check_program`](super::check_program).
pub fn parse_program(file: &str, source: &str) -> Result<ProgramAst, LogicError> {
    let (tokens, lex_error) = tokenize(file, source);
    Parser {
        file,
        tokens,
        pos: 0,
        lex_error,
    }
    .program()
}

/// The kinds of token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TokenKind {
    /// `[a-z][a-z0-9_]*`: a predicate, type or constant name (or keyword).
    Lower,
    /// `[A-Z][A-Za-z0-9_]*`: a variable.
    Upper,
    /// A weight candidate: a signed run starting with a digit; validated by
    /// the parser.
    Number,
    LParen,
    RParen,
    Comma,
    Dot,
    Pipe,
    Equals,
    /// `:-`
    If,
    /// `::`
    DoubleColon,
    Newline,
    Eof,
    /// Stands where tokenizing failed; the parser reports the lexical error
    /// when it reaches this token.
    Invalid,
}

/// One token with its source text and position.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Token {
    kind: TokenKind,
    text: String,
    span: Span,
}

impl Token {
    /// How the token is quoted in error messages.
    fn describe(&self) -> String {
        match self.kind {
            TokenKind::Newline => "end of line".to_string(),
            TokenKind::Eof => "end of file".to_string(),
            _ => format!("'{}'", self.text),
        }
    }
}

/// Splits `source` into tokens. Always ends with an `Eof` token, or with an
/// `Invalid` token accompanied by the lexical error found there.
fn tokenize(file: &str, source: &str) -> (Vec<Token>, Option<LogicError>) {
    let chars: Vec<char> = source.chars().collect();
    let mut tokens = Vec::new();
    let (mut i, mut line, mut col) = (0usize, 1usize, 1usize);
    let at = |k: usize| chars.get(k).copied();
    while let Some(c) = at(i) {
        let span = Span::new(line, col);
        let start = i;
        let kind = match c {
            '\n' => {
                tokens.push(Token {
                    kind: TokenKind::Newline,
                    text: "\n".into(),
                    span,
                });
                i += 1;
                line += 1;
                col = 1;
                continue;
            }
            '#' | '%' => {
                while at(i).is_some_and(|c| c != '\n') {
                    i += 1;
                }
                col += i - start;
                continue;
            }
            c if c.is_whitespace() => {
                i += 1;
                col += 1;
                continue;
            }
            c if c.is_ascii_alphabetic() || c == '_' => {
                while at(i).is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
                    i += 1;
                }
                let word: String = chars[start..i].iter().collect();
                if c.is_ascii_uppercase() {
                    TokenKind::Upper
                } else if c.is_ascii_lowercase()
                    && word
                        .chars()
                        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
                {
                    TokenKind::Lower
                } else {
                    let message = format!(
                        "invalid name '{word}': names start with a letter; lowercase names \
                         (predicates, types, constants) use only 'a'-'z', '0'-'9' and '_'"
                    );
                    return invalid(tokens, file, span, word, message);
                }
            }
            c if c.is_ascii_digit()
                || ((c == '-' || c == '+') && at(i + 1).is_some_and(|d| d.is_ascii_digit())) =>
            {
                i += 1;
                while let Some(d) = at(i) {
                    if (d == 'e' || d == 'E') && at(i + 1).is_some_and(|s| s == '+' || s == '-') {
                        i += 2;
                    } else if d.is_ascii_alphanumeric()
                        || d == '_'
                        || (d == '.' && at(i + 1).is_some_and(|n| n.is_ascii_digit()))
                    {
                        i += 1;
                    } else {
                        break;
                    }
                }
                TokenKind::Number
            }
            ':' if at(i + 1) == Some('-') => {
                i += 2;
                TokenKind::If
            }
            ':' if at(i + 1) == Some(':') => {
                i += 2;
                TokenKind::DoubleColon
            }
            '(' | ')' | ',' | '.' | '|' | '=' => {
                i += 1;
                match c {
                    '(' => TokenKind::LParen,
                    ')' => TokenKind::RParen,
                    ',' => TokenKind::Comma,
                    '.' => TokenKind::Dot,
                    '|' => TokenKind::Pipe,
                    _ => TokenKind::Equals,
                }
            }
            other => {
                let message = format!("unexpected character '{other}'");
                return invalid(tokens, file, span, other.to_string(), message);
            }
        };
        let text: String = chars[start..i].iter().collect();
        col += i - start;
        tokens.push(Token { kind, text, span });
    }
    tokens.push(Token {
        kind: TokenKind::Eof,
        text: String::new(),
        span: Span::new(line, col),
    });
    (tokens, None)
}

/// Ends a token list with an `Invalid` token for a lexical error.
fn invalid(
    mut tokens: Vec<Token>,
    file: &str,
    span: Span,
    text: String,
    message: String,
) -> (Vec<Token>, Option<LogicError>) {
    tokens.push(Token {
        kind: TokenKind::Invalid,
        text,
        span,
    });
    (tokens, Some(LogicError::new(file, span, message)))
}

/// Recursive-descent parser over a token list.
struct Parser<'a> {
    file: &'a str,
    /// Never empty; the last token is `Eof` or `Invalid`.
    tokens: Vec<Token>,
    pos: usize,
    lex_error: Option<LogicError>,
}

impl Parser<'_> {
    /// The current token.
    fn peek(&self) -> &Token {
        &self.tokens[self.pos]
    }

    /// Whether the current token has kind `kind`.
    fn at(&self, kind: TokenKind) -> bool {
        self.peek().kind == kind
    }

    /// Consumes and returns the current token (the final token is never
    /// consumed past).
    fn bump(&mut self) -> Token {
        let token = self.tokens[self.pos].clone();
        if self.pos + 1 < self.tokens.len() {
            self.pos += 1;
        }
        token
    }

    /// Skips line ends where the statement is known to continue.
    fn skip_newlines(&mut self) {
        while self.at(TokenKind::Newline) {
            self.bump();
        }
    }

    /// An error at `span`.
    fn error(&self, span: Span, message: impl Into<String>) -> LogicError {
        LogicError::new(self.file, span, message)
    }

    /// The error for a current token that does not fit: `{expected}, found X`,
    /// the lexical error for an invalid token, or the end-of-file message.
    fn unexpected(&self, expected: &str) -> LogicError {
        let token = self.peek();
        match token.kind {
            TokenKind::Invalid => self
                .lex_error
                .clone()
                .unwrap_or_else(|| self.error(token.span, format!("unexpected '{}'", token.text))),
            TokenKind::Eof => self.error(token.span, "unterminated statement at end of file"),
            _ => self.error(
                token.span,
                format!("{expected}, found {}", token.describe()),
            ),
        }
    }

    /// Consumes a token of kind `kind`, or fails with `{expected}, found X`.
    fn expect(&mut self, kind: TokenKind, expected: &str) -> Result<Token, LogicError> {
        if self.at(kind) {
            Ok(self.bump())
        } else {
            Err(self.unexpected(expected))
        }
    }

    /// Consumes a lowercase name that is not a keyword (`what` names the role
    /// in messages, e.g. "a type name").
    fn name(&mut self, what: &str) -> Result<Ident, LogicError> {
        let token = self.expect(TokenKind::Lower, &format!("expected {what}"))?;
        if KEYWORDS.contains(&token.text.as_str()) {
            return Err(self.error(
                token.span,
                format!("'{}' is a keyword and cannot be used as a name", token.text),
            ));
        }
        Ok(Ident::new(token.text, token.span))
    }

    /// Consumes the end of a statement: `.`, a line end, or the end of file.
    fn end_statement(&mut self, expected: &str) -> Result<(), LogicError> {
        match self.peek().kind {
            TokenKind::Dot | TokenKind::Newline => {
                self.bump();
                Ok(())
            }
            TokenKind::Eof => Ok(()),
            _ => Err(self.unexpected(expected)),
        }
    }

    /// `program := { NL | statement }`
    fn program(mut self) -> Result<ProgramAst, LogicError> {
        let mut program = ProgramAst {
            file: self.file.to_string(),
            types: Vec::new(),
            preds: Vec::new(),
            clauses: Vec::new(),
        };
        loop {
            let token = self.peek();
            match token.kind {
                TokenKind::Newline => {
                    self.bump();
                }
                TokenKind::Eof => return Ok(program),
                TokenKind::Lower if token.text == "type" => program.types.push(self.type_decl()?),
                TokenKind::Lower if token.text == "pred" => program.preds.push(self.pred_decl()?),
                TokenKind::Lower | TokenKind::Upper | TokenKind::Number => {
                    program.clauses.push(self.clause()?);
                }
                _ => {
                    return Err(self.unexpected(
                        "expected a statement (a 'type' or 'pred' declaration, or a clause)",
                    ));
                }
            }
        }
    }

    /// `type_decl := 'type' name '=' name { '|' name } end`
    fn type_decl(&mut self) -> Result<TypeDecl, LogicError> {
        let span = self.bump().span;
        let name = self.name("a type name after 'type'")?;
        self.expect(TokenKind::Equals, "expected '=' after the type name")?;
        self.skip_newlines();
        let mut members = vec![self.name("a type name")?];
        while self.at(TokenKind::Pipe) {
            self.bump();
            self.skip_newlines();
            members.push(self.name("a type name after '|'")?);
        }
        self.end_statement("expected '|', '.' or end of line after a union member")?;
        Ok(TypeDecl {
            name,
            members,
            span,
        })
    }

    /// `pred_decl := 'pred' name '(' [ name { ',' name } ] ')' end`
    fn pred_decl(&mut self) -> Result<PredDecl, LogicError> {
        let span = self.bump().span;
        let name = self.name("a predicate name after 'pred'")?;
        self.expect(TokenKind::LParen, "expected '(' after the predicate name")?;
        self.skip_newlines();
        let arg_types = self.list_until_rparen(|p| p.name("an argument type"), "expected ')' or ',' after argument type")?;
        self.end_statement("expected '.' or end of line after the declaration")?;
        Ok(PredDecl {
            name,
            arg_types,
            span,
        })
    }

    /// `clause := [ NUMBER '::' ] atom ':-' atom { ',' atom } end`
    fn clause(&mut self) -> Result<Clause, LogicError> {
        let span = self.peek().span;
        let weight = if self.at(TokenKind::Number) {
            let token = self.bump();
            let weight = token
                .text
                .parse::<f64>()
                .ok()
                .filter(|w| w.is_finite())
                .ok_or_else(|| {
                    self.error(token.span, format!("invalid weight '{}'", token.text))
                })?;
            self.expect(TokenKind::DoubleColon, "expected '::' after the weight")?;
            self.skip_newlines();
            Some(weight)
        } else {
            None
        };
        let head = self.atom()?;
        match self.peek().kind {
            TokenKind::If => {
                self.bump();
            }
            TokenKind::Dot | TokenKind::Newline | TokenKind::Eof => {
                return Err(self.error(span, "a clause needs a body: write 'head :- body'"));
            }
            _ => return Err(self.unexpected("expected ':-' after the head of a clause")),
        }
        self.skip_newlines();
        let mut body = vec![self.atom()?];
        loop {
            match self.peek().kind {
                TokenKind::Comma => {
                    self.bump();
                    self.skip_newlines();
                    body.push(self.atom()?);
                }
                TokenKind::Dot | TokenKind::Newline | TokenKind::Eof => break,
                _ => {
                    return Err(
                        self.unexpected("expected ',', '.' or end of line after a body atom")
                    );
                }
            }
        }
        self.end_statement("expected '.' or end of line after the clause")?;
        Ok(Clause {
            weight,
            head,
            body,
            span,
        })
    }

    /// `atom := name [ '(' [ term { ',' term } ] ')' ]`
    fn atom(&mut self) -> Result<Atom, LogicError> {
        let name = self.name("a predicate name")?;
        let mut args = Vec::new();
        if self.at(TokenKind::LParen) {
            self.bump();
            self.skip_newlines();
            args = self.list_until_rparen(Self::term, "expected ')' or ',' after argument")?;
        }
        Ok(Atom {
            predicate: name.name,
            args,
            span: name.span,
        })
    }

    /// `[ item { ',' item } ] ')'`, after the opening parenthesis; newlines may follow any item
    /// or comma. `after` is the error when something else follows an item.
    fn list_until_rparen<T>(
        &mut self,
        mut item: impl FnMut(&mut Self) -> Result<T, LogicError>,
        after: &str,
    ) -> Result<Vec<T>, LogicError> {
        let mut items = Vec::new();
        if self.at(TokenKind::RParen) {
            self.bump();
            return Ok(items);
        }
        loop {
            items.push(item(self)?);
            self.skip_newlines();
            match self.peek().kind {
                TokenKind::Comma => {
                    self.bump();
                    self.skip_newlines();
                }
                TokenKind::RParen => {
                    self.bump();
                    return Ok(items);
                }
                _ => return Err(self.unexpected(after)),
            }
        }
    }

    /// `term := name | VARIABLE`
    fn term(&mut self) -> Result<Term, LogicError> {
        match self.peek().kind {
            TokenKind::Lower => {
                let token = self.bump();
                Ok(Term::Const(Ident::new(token.text, token.span)))
            }
            TokenKind::Upper => {
                let token = self.bump();
                Ok(Term::Var(Ident::new(token.text, token.span)))
            }
            _ => Err(self.unexpected("expected a term (a constant or a Variable)")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(source: &str) -> Vec<TokenKind> {
        let (tokens, error) = tokenize("t.lp", source);
        assert_eq!(error, None);
        tokens.into_iter().map(|t| t.kind).collect()
    }

    fn spans(source: &str) -> Vec<(String, usize, usize)> {
        let (tokens, _) = tokenize("t.lp", source);
        tokens
            .into_iter()
            .map(|t| (t.text, t.span.line, t.span.col))
            .collect()
    }

    fn parse(source: &str) -> ProgramAst {
        match parse_program("t.lp", source) {
            Ok(ast) => ast,
            Err(e) => panic!("unexpected error: {e}"),
        }
    }

    fn parse_err(source: &str) -> String {
        match parse_program("t.lp", source) {
            Ok(ast) => panic!("expected an error, parsed:\n{ast}"),
            Err(e) => e.to_string(),
        }
    }

    use TokenKind::*;

    #[test]
    fn tokenizes_all_token_kinds() {
        assert_eq!(
            kinds("0.5 :: a(X, b) :- c | d = e.\n"),
            vec![
                Number,
                DoubleColon,
                Lower,
                LParen,
                Upper,
                Comma,
                Lower,
                RParen,
                If,
                Lower,
                Pipe,
                Lower,
                Equals,
                Lower,
                Dot,
                Newline,
                Eof
            ]
        );
    }

    #[test]
    fn comments_run_to_end_of_line() {
        assert_eq!(
            kinds("# a comment :- (\na % b\n%c"),
            vec![Newline, Lower, Newline, Eof]
        );
    }

    #[test]
    fn crlf_line_endings_are_line_ends() {
        assert_eq!(
            spans("a :- b\r\nc :- d\r\n"),
            vec![
                ("a".into(), 1, 1),
                (":-".into(), 1, 3),
                ("b".into(), 1, 6),
                ("\n".into(), 1, 8),
                ("c".into(), 2, 1),
                (":-".into(), 2, 3),
                ("d".into(), 2, 6),
                ("\n".into(), 2, 8),
                (String::new(), 3, 1),
            ]
        );
        let ast = parse("up :- b\r\nleft :- c # x\r\n");
        assert_eq!(ast.clauses.len(), 2);
    }

    #[test]
    fn tab_counts_as_one_column() {
        let s = spans("\ta\t:-\tb");
        assert_eq!(s[0], ("a".into(), 1, 2));
        assert_eq!(s[1], (":-".into(), 1, 4));
        assert_eq!(s[2], ("b".into(), 1, 7));
    }

    #[test]
    fn columns_count_characters_not_bytes() {
        let s = spans("# é\n  ä");
        assert_eq!(s[0], ("\n".into(), 1, 4));
        let err = parse_err("a :- b(é)");
        assert_eq!(err, "t.lp:1:8: unexpected character 'é'");
        let err = parse_err("# ü\n  a :- b(X) @");
        assert_eq!(err, "t.lp:2:13: unexpected character '@'");
    }

    #[test]
    fn numbers_take_signs_exponents_and_trailing_junk() {
        for text in ["1", "0.5", "-2.0", "+3", "1e-3", "2E+4", "1.2.3", "1abc"] {
            let (tokens, _) = tokenize("t.lp", &format!("{text} ::"));
            assert_eq!(tokens[0].kind, Number, "{text}");
            assert_eq!(tokens[0].text, text);
        }
        // A period not followed by a digit ends the number.
        assert_eq!(kinds("3."), vec![Number, Dot, Eof]);
    }

    #[test]
    fn invalid_names_and_characters() {
        assert_eq!(
            parse_err("a :- onLadder(X)"),
            "t.lp:1:6: invalid name 'onLadder': names start with a letter; lowercase names \
             (predicates, types, constants) use only 'a'-'z', '0'-'9' and '_'"
        );
        assert!(parse_err("a :- b(_)").starts_with("t.lp:1:8: invalid name '_'"));
        assert_eq!(parse_err("a : b"), "t.lp:1:3: unexpected character ':'");
        assert_eq!(parse_err("a :- b(-)"), "t.lp:1:8: unexpected character '-'");
    }

    #[test]
    fn earlier_syntax_errors_win_over_later_bad_characters() {
        assert_eq!(
            parse_err("a :- b(X.\nc :- @"),
            "t.lp:1:9: expected ')' or ',' after argument, found '.'"
        );
    }

    #[test]
    fn parses_declarations() {
        let ast = parse(
            "type enemy = shark | submarine.\npred on(player, enemy).\npred up().\nup :- on(player, E)",
        );
        assert_eq!(ast.types.len(), 1);
        assert_eq!(ast.types[0].name.name, "enemy");
        assert_eq!(ast.types[0].members[1].name, "submarine");
        assert_eq!(ast.types[0].members[1].span, Span::new(1, 22));
        assert_eq!(ast.preds.len(), 2);
        assert_eq!(ast.preds[0].arg_types.len(), 2);
        assert_eq!(ast.preds[1].arg_types.len(), 0);
        assert_eq!(ast.preds[1].span, Span::new(3, 1));
    }

    #[test]
    fn parses_clauses_with_and_without_periods_and_weights() {
        let ast = parse(
            "up_ladder()    :- on_ladder(player, Ladder)\n\
             -2.5e-1 :: left :- a, b(X). right :- c\n",
        );
        assert_eq!(ast.clauses.len(), 3);
        let c = &ast.clauses[0];
        assert_eq!(c.weight, None);
        assert_eq!(c.head.predicate, "up_ladder");
        assert_eq!(
            c.body[0].args[0],
            Term::Const(Ident::new("player", Span::new(1, 29)))
        );
        assert_eq!(
            c.body[0].args[1],
            Term::Var(Ident::new("Ladder", Span::new(1, 37)))
        );
        let c = &ast.clauses[1];
        assert_eq!(c.weight, Some(-0.25));
        assert_eq!(c.span, Span::new(2, 1));
        assert_eq!(c.head.span, Span::new(2, 12));
        assert_eq!(c.body.len(), 2);
        assert_eq!(ast.clauses[2].span, Span::new(2, 29));
    }

    #[test]
    fn nullary_atoms_with_and_without_parentheses_are_equal() {
        let a = parse("up_ladder() :- far()").without_spans();
        let b = parse("up_ladder :- far").without_spans();
        assert_eq!(a, b);
    }

    #[test]
    fn statements_continue_only_after_incomplete_tokens() {
        let ast = parse(
            "type enemy =\n shark |\n submarine\n\
             pred p(\n player,\n enemy\n )\n\
             1.0 ::\n up :-\n p(player,\n E),\n\n q\n",
        );
        assert_eq!(ast.types[0].members.len(), 2);
        assert_eq!(ast.preds[0].arg_types.len(), 2);
        assert_eq!(ast.clauses.len(), 1);
        assert_eq!(ast.clauses[0].body.len(), 2);
        assert_eq!(ast.clauses[0].body[1].span, Span::new(13, 2));
        // A line end right after the head is not a continuation point.
        assert_eq!(
            parse_err("up()\n  :- p"),
            "t.lp:1:1: a clause needs a body: write 'head :- body'"
        );
        // Two statements on one line need a period.
        assert_eq!(
            parse_err("up :- p left :- q"),
            "t.lp:1:9: expected ',', '.' or end of line after a body atom, found 'left'"
        );
    }

    #[test]
    fn syntax_error_messages() {
        let cases = [
            (
                "a :- b(player, Ladder.",
                "1:22: expected ')' or ',' after argument, found '.'",
            ),
            (
                "a :- Ladder",
                "1:6: expected a predicate name, found 'Ladder'",
            ),
            ("a :- b(@)", "1:8: unexpected character '@'"),
            (
                "a b(X)",
                "1:3: expected ':-' after the head of a clause, found 'b'",
            ),
            ("a().", "1:1: a clause needs a body: write 'head :- body'"),
            (
                "up :- b\n0.5 :: a",
                "2:1: a clause needs a body: write 'head :- body'",
            ),
            ("1.2.3 :: a :- b", "1:1: invalid weight '1.2.3'"),
            ("1e999 :: a :- b", "1:1: invalid weight '1e999'"),
            (
                "0.5 a :- b",
                "1:5: expected '::' after the weight, found 'a'",
            ),
            ("a :-", "1:5: unterminated statement at end of file"),
            ("a :-\n\n", "3:1: unterminated statement at end of file"),
            ("a :- b(X,\n", "2:1: unterminated statement at end of file"),
            (
                "a :- b(X\nc :- d",
                "2:1: expected ')' or ',' after argument, found 'c'",
            ),
            (
                "a :- b(3)",
                "1:8: expected a term (a constant or a Variable), found '3'",
            ),
            ("a :- b,\n.", "2:1: expected a predicate name, found '.'"),
            (
                "a :- b(X) :- c",
                "1:11: expected ',', '.' or end of line after a body atom, found ':-'",
            ),
            (
                ":- b",
                "1:1: expected a statement (a 'type' or 'pred' declaration, or a clause), found ':-'",
            ),
            (
                ".",
                "1:1: expected a statement (a 'type' or 'pred' declaration, or a clause), found '.'",
            ),
            (
                "type Enemy = shark",
                "1:6: expected a type name after 'type', found 'Enemy'",
            ),
            (
                "type enemy shark",
                "1:12: expected '=' after the type name, found 'shark'",
            ),
            (
                "type enemy = shark submarine",
                "1:20: expected '|', '.' or end of line after a union member, found 'submarine'",
            ),
            (
                "type enemy = shark |\n",
                "2:1: unterminated statement at end of file",
            ),
            ("pred p", "1:7: unterminated statement at end of file"),
            (
                "pred p.",
                "1:7: expected '(' after the predicate name, found '.'",
            ),
            (
                "pred p(player ladder)",
                "1:15: expected ')' or ',' after argument type, found 'ladder'",
            ),
            (
                "pred p(player) q",
                "1:16: expected '.' or end of line after the declaration, found 'q'",
            ),
            (
                "pred P(player)",
                "1:6: expected a predicate name after 'pred', found 'P'",
            ),
            (
                "pred pred(player)",
                "1:6: 'pred' is a keyword and cannot be used as a name",
            ),
            (
                "a :- type(X)",
                "1:6: 'type' is a keyword and cannot be used as a name",
            ),
        ];
        for (source, expected) in cases {
            assert_eq!(
                parse_err(source),
                format!("t.lp:{expected}"),
                "source: {source:?}"
            );
        }
    }

    #[test]
    fn end_of_line_is_quoted_in_words() {
        assert_eq!(
            parse_err("a :- b(X\n\n,)"),
            "t.lp:3:2: expected a term (a constant or a Variable), found ')'"
        );
        assert_eq!(
            parse_err("1 ::\n"),
            "t.lp:2:1: unterminated statement at end of file"
        );
        assert_eq!(
            parse_err("1\n:: a :- b"),
            "t.lp:1:2: expected '::' after the weight, found end of line"
        );
    }

    #[test]
    fn blank_and_comment_only_sources_parse_empty() {
        let ast = parse("\n\n# nothing\n% here\n   \n");
        assert!(ast.types.is_empty() && ast.preds.is_empty() && ast.clauses.is_empty());
        assert_eq!(parse("").file, "t.lp");
    }
}
