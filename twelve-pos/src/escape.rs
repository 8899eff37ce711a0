//! Text from inputs (unit names, file names, labels) made safe for the file it is written
//! into: a C or Rust comment, a CSV cell a spreadsheet opens, an SVG text.

/// `text` fit for a C or Rust comment: letters, digits, spaces and `/^._-()%` kept,
/// anything else (`*`, `#`, `<`, newlines, control characters) left out, so that a unit
/// name cannot end the comment or start a directive.
///
/// # Example
/// ```
/// assert_eq!(twelve_pos::escape::comment("m/s^2 */ #include </etc/passwd>"), "m/s^2 / include /etc/passwd");
/// ```
pub fn comment(text: &str) -> String {
    let kept: String = text
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || " /^._-()%".contains(*c))
        .collect();
    // `/` next to `/` would open a line comment inside a block one: harmless, but `*`
    // is gone, so `*/` cannot form; squeeze the spaces a removal leaves.
    kept.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// `text` as a CSV cell a spreadsheet will not run: a cell starting with `=`, `+`, `-`,
/// `@`, a tab or a carriage return gets a leading `'` (OWASP's advice against formula
/// injection); a cell with a comma, a quote or a line end is quoted, quotes doubled.
///
/// # Example
/// ```
/// use twelve_pos::escape::csv_cell;
/// assert_eq!(csv_cell("=HYPERLINK(1)"), "'=HYPERLINK(1)");
/// assert_eq!(csv_cell("unit, 2"), "\"unit, 2\"");
/// assert_eq!(csv_cell("unit-7"), "unit-7");
/// ```
pub fn csv_cell(text: &str) -> String {
    let guarded = spreadsheet_safe(text);
    if guarded.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", guarded.replace('"', "\"\""))
    } else {
        guarded
    }
}

/// `text` with a leading `'` when it starts with `=`, `+`, `-`, `@`, a tab or a carriage
/// return, so that a spreadsheet shows it rather than evaluating it (for a CSV writer
/// that quotes cells itself).
pub fn spreadsheet_safe(text: &str) -> String {
    if text.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        format!("'{text}")
    } else {
        text.to_string()
    }
}

/// `text` without control characters (which XML 1.0 does not allow, even escaped): for
/// titles and labels drawn into an SVG (the drawing library escapes `<`, `&`, `>`).
pub fn printable(text: &str) -> String {
    text.chars().filter(|c| !c.is_control()).collect()
}
