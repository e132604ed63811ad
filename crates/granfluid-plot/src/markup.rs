//! The small text markup: `_{...}` and `^{...}` for subscripts and superscripts, `_x` and `^x`
//! for a single character, `\_` and `\^` for the characters themselves.

/// Vertical placement of a piece of text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    /// On the baseline, at full size.
    Normal,
    /// Lowered and smaller.
    Sub,
    /// Raised and smaller.
    Sup,
}

impl Level {
    /// Font size as a fraction of the size of normal text.
    pub fn scale(self) -> f64 {
        match self {
            Level::Normal => 1.0,
            Level::Sub | Level::Sup => 0.7,
        }
    }

    /// Downward shift of the baseline as a fraction of the size of normal text.
    pub fn drop(self) -> f64 {
        match self {
            Level::Normal => 0.0,
            Level::Sub => 0.25,
            Level::Sup => -0.4,
        }
    }
}

/// A run of text at one level.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Span {
    pub text: String,
    pub level: Level,
}

/// Splits `s` into spans; adjacent spans at the same level are merged and empty ones dropped.
/// A `_` or `^` at the end, or an unclosed `{`, is kept as it stands or runs to the end.
pub(crate) fn parse(s: &str) -> Vec<Span> {
    let mut spans: Vec<Span> = Vec::new();
    let mut push = |text: &str, level: Level| {
        if text.is_empty() {
            return;
        }
        match spans.last_mut() {
            Some(last) if last.level == level => last.text.push_str(text),
            _ => spans.push(Span {
                text: text.to_string(),
                level,
            }),
        }
    };
    let chars: Vec<char> = s.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let level = match c {
            '_' => Level::Sub,
            '^' => Level::Sup,
            '\\' if matches!(chars.get(i + 1), Some('_' | '^')) => {
                push(&chars[i + 1].to_string(), Level::Normal);
                i += 2;
                continue;
            }
            _ => {
                push(&c.to_string(), Level::Normal);
                i += 1;
                continue;
            }
        };
        match chars.get(i + 1) {
            None => {
                push(&c.to_string(), Level::Normal);
                i += 1;
            }
            Some('{') => {
                let end = chars[i + 2..]
                    .iter()
                    .position(|&c| c == '}')
                    .map_or(chars.len(), |k| i + 2 + k);
                let inner: String = chars[i + 2..end].iter().collect();
                push(&inner, level);
                i = end + 1;
            }
            Some(&x) => {
                push(&x.to_string(), level);
                i += 2;
            }
        }
    }
    spans
}

#[cfg(test)]
mod tests {
    use super::*;

    fn show(s: &str) -> Vec<(String, Level)> {
        parse(s).into_iter().map(|sp| (sp.text, sp.level)).collect()
    }

    fn n(s: &str) -> (String, Level) {
        (s.to_string(), Level::Normal)
    }

    fn sub(s: &str) -> (String, Level) {
        (s.to_string(), Level::Sub)
    }

    fn sup(s: &str) -> (String, Level) {
        (s.to_string(), Level::Sup)
    }

    #[test]
    fn parses_sub_and_superscripts() {
        assert_eq!(show("plain (a, b)"), vec![n("plain (a, b)")]);
        assert_eq!(show("C_l(q, t)"), vec![n("C"), sub("l"), n("(q, t)")]);
        assert_eq!(show("D_T(q)"), vec![n("D"), sub("T"), n("(q)")]);
        assert_eq!(
            show("F_{incoh}(q, t)"),
            vec![n("F"), sub("incoh"), n("(q, t)")]
        );
        assert_eq!(show("ω_{max}"), vec![n("ω"), sub("max")]);
        assert_eq!(
            show("⟨Δr^2⟩ (a^2)"),
            vec![n("⟨Δr"), sup("2"), n("⟩ (a"), sup("2"), n(")")]
        );
        assert_eq!(
            show("t (a (m/T)^{1/2})"),
            vec![n("t (a (m/T)"), sup("1/2"), n(")")]
        );
        assert_eq!(show("x_1^2"), vec![n("x"), sub("1"), sup("2")]);
    }

    #[test]
    fn escapes_and_loose_ends() {
        assert_eq!(show(r"a\_b\^c"), vec![n("a_b^c")]);
        assert_eq!(show(r"a\b"), vec![n(r"a\b")]);
        assert_eq!(show("a_"), vec![n("a_")]);
        assert_eq!(show("a^{12"), vec![n("a"), sup("12")]);
        assert_eq!(show("a_{}b"), vec![n("ab")]);
        assert_eq!(show("ω_{max}^{2}"), vec![n("ω"), sub("max"), sup("2")]);
    }
}
