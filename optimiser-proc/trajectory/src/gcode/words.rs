//! Lexical level of the G-code reader (ISO 6983-1 §5, RS274/NGC §3.3): a line is split into words, a letter
//! and a number; `( … )` and `;` comments, a `%` tape mark and a `:` alignment/program label are dropped.
//! Parameters and expressions (`#`, `[`, `]`, `=`), macro statements (`IF`, `WHILE`, `GOTO`, …) and block delete
//! (`/`) are refused here, with the offending text.

/// One word of a block: letter, value and the source text (for messages).
#[derive(Debug, Clone)]
pub(super) struct Word {
    /// Upper-case letter.
    pub(super) letter: char,
    /// The number.
    pub(super) value: f64,
    /// Letter and number as written (letter upper-cased).
    pub(super) text: String,
}

/// Macro and program-flow keywords of Fanuc custom macro B and LinuxCNC O-codes.
const MACRO_KEYWORDS: &[&str] = &[
    "IF",
    "THEN",
    "ELSE",
    "ELSEIF",
    "ENDIF",
    "WHILE",
    "ENDWHILE",
    "DO",
    "END",
    "GOTO",
    "SUB",
    "ENDSUB",
    "CALL",
    "RETURN",
    "REPEAT",
    "ENDREPEAT",
    "BREAK",
    "CONTINUE",
    "EQ",
    "NE",
    "GT",
    "GE",
    "LT",
    "LE",
    "AND",
    "OR",
    "XOR",
];

/// Splits a line into words, removing comments. The error is the message (the caller locates it).
pub(super) fn tokenize(raw: &str) -> Result<Vec<Word>, String> {
    let mut words = Vec::new();
    let chars: Vec<char> = raw.chars().collect();
    if raw.trim() == "%" {
        return Ok(words);
    }
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if c == ';' {
            break;
        } else if c == '(' {
            match chars[i + 1..].iter().position(|&d| d == ')') {
                Some(k) => {
                    if chars[i + 1..i + 1 + k].contains(&'(') {
                        return Err("nested comment '(' inside '( … )'".into());
                    }
                    i += k + 2;
                }
                None => return Err("unclosed comment '('".into()),
            }
        } else if c.is_ascii_alphabetic() {
            let run: String = chars[i..]
                .iter()
                .take_while(|d| d.is_ascii_alphabetic())
                .collect::<String>()
                .to_ascii_uppercase();
            if run.len() > 1 && MACRO_KEYWORDS.contains(&run.as_str()) {
                return Err(format!(
                    "'{run}': macro statements and program flow (IF, WHILE, GOTO, …) are not supported: post \
                     the program without macros"
                ));
            }
            let letter = c.to_ascii_uppercase();
            let mut j = i + 1;
            while j < chars.len() && (chars[j] == ' ' || chars[j] == '\t') {
                j += 1;
            }
            let start = j;
            while j < chars.len()
                && (chars[j].is_ascii_digit() || matches!(chars[j], '.' | '+' | '-'))
            {
                j += 1;
            }
            let number: String = chars[start..j].iter().collect();
            let text: String = std::iter::once(letter).chain(number.chars()).collect();
            if number.is_empty() {
                let next: String = chars[start..].iter().take(8).collect();
                return Err(format!(
                    "word '{letter}' has no number (followed by \"{next}\")"
                ));
            }
            // `7.5e1`: a float literal of other languages, not G-code (an E right after a number would read
            // as an unsupported E word, which misleads).
            if matches!(chars.get(j), Some('e' | 'E')) && number.chars().any(|d| d.is_ascii_digit())
            {
                let mut k = j + 1;
                if matches!(chars.get(k), Some('+' | '-')) {
                    k += 1;
                }
                if chars.get(k).is_some_and(char::is_ascii_digit) {
                    while chars.get(k).is_some_and(char::is_ascii_digit) {
                        k += 1;
                    }
                    let literal: String = chars[start..k].iter().collect();
                    let hint = literal
                        .parse::<f64>()
                        .map(|v| format!(" (write {letter}{v})"))
                        .unwrap_or_default();
                    return Err(format!(
                        "'{letter}{literal}': exponent notation is not G-code{hint}"
                    ));
                }
            }
            let value: f64 = number
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| format!("malformed number in word '{text}'"))?;
            words.push(Word {
                letter,
                value,
                text,
            });
            i = j;
        } else if c == '%' && words.is_empty() && i == 0 {
            i += 1;
        } else if c == ':' && words.is_empty() && chars.get(i + 1).is_some_and(char::is_ascii_digit)
        {
            // `:1234`: the ISO alignment mark / program number (as O1234); ignored like N.
            i += 1;
            while i < chars.len() && chars[i].is_ascii_digit() {
                i += 1;
            }
        } else {
            let what = match c {
                '#' | '[' | ']' | '=' => "parameters and expressions are not supported",
                '/' => "block delete '/' is not supported",
                _ => "unexpected character",
            };
            return Err(format!("'{c}': {what}"));
        }
    }
    Ok(words)
}
