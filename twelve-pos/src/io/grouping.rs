//! Dot thousands separators, told from decimals. A spreadsheet set to a European number
//! format writes counts as `16.384` (with `;` between cells) but `512` below a thousand;
//! read as decimals, every reading of a thousand or more comes out 1000x too small and
//! the calibration is silently wrong. A column whose every dotted cell is a group of
//! three digits after a leading digit that is not 0 (`16.384`, `-1.024`, `2.048.000`), and
//! that also holds plain integers, is that format: the reader refuses it, naming a cell.
//! A column with any other decimal (`0.981`, `9.81`, `1.0243`) is decimals.

use crate::Error;

/// How one accelerometer column's cells are written, so far.
#[derive(Debug, Clone, Default)]
struct Column {
    /// The first cell written as digit groups: its line, 1-based column and text.
    grouped: Option<(u64, usize, String)>,
    /// Cells that are decimals of another form.
    decimals: usize,
    /// Cells that are plain integers.
    integers: usize,
}

/// The three accelerometer columns' cell forms (see the module doc).
#[derive(Debug, Clone, Default)]
pub(super) struct Grouping {
    columns: [Column; 3],
}

/// What a number cell looks like.
#[derive(Debug, PartialEq)]
enum Form {
    Integer,
    Grouped,
    Decimal,
}

fn form(cell: &str) -> Option<Form> {
    let c = cell.trim().trim_matches('"');
    let c = c.strip_prefix(['-', '+']).unwrap_or(c);
    if c.is_empty() {
        return None;
    }
    if c.bytes().all(|b| b.is_ascii_digit()) {
        return Some(Form::Integer);
    }
    let mut groups = c.split('.');
    let lead = groups.next().unwrap_or("");
    let grouped = (1..=3).contains(&lead.len())
        && !lead.starts_with('0')
        && lead.bytes().all(|b| b.is_ascii_digit())
        && c.contains('.')
        && groups.all(|g| g.len() == 3 && g.bytes().all(|b| b.is_ascii_digit()));
    Some(if grouped {
        Form::Grouped
    } else {
        Form::Decimal
    })
}

impl Grouping {
    /// Notes the cell of accelerometer axis `k` at `line`, `column` (1-based).
    pub(super) fn see(&mut self, k: usize, cell: &str, line: u64, column: usize) {
        let col = &mut self.columns[k];
        match form(cell) {
            Some(Form::Integer) => col.integers += 1,
            Some(Form::Decimal) => col.decimals += 1,
            Some(Form::Grouped) if col.grouped.is_none() => {
                col.grouped = Some((line, column, cell.trim().to_string()));
            }
            Some(Form::Grouped) | None => {}
        }
    }

    /// The error for a column written with dot thousands separators, if one is.
    pub(super) fn check(&self, source: &str, names: &[String; 3]) -> Result<(), Error> {
        for (col, name) in self.columns.iter().zip(names) {
            if let (Some((line, column, cell)), 0, 1..) = (&col.grouped, col.decimals, col.integers)
            {
                return Err(super::csv_error(
                    source,
                    *line,
                    *column,
                    format!(
                        "{name} is written with dot thousands separators: '{cell}' beside plain integers, so every reading of a thousand or more would be read 1000x too small; export the numbers without thousands separators (a spreadsheet's number format)"
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digit_groups_are_told_from_decimals() {
        for (cell, want) in [
            ("16.384", Some(Form::Grouped)),
            ("-1.024", Some(Form::Grouped)),
            ("2.048.000", Some(Form::Grouped)),
            ("512", Some(Form::Integer)),
            ("-7", Some(Form::Integer)),
            ("0.981", Some(Form::Decimal)),
            ("9.81", Some(Form::Decimal)),
            ("1.0243", Some(Form::Decimal)),
            ("1,5", Some(Form::Decimal)),
            ("1e3", Some(Form::Decimal)),
            ("", None),
        ] {
            assert_eq!(form(cell), want, "{cell}");
        }
    }

    #[test]
    fn a_column_of_groups_and_integers_is_refused_and_one_with_decimals_is_not() {
        let names = ["ax", "ay", "az"].map(String::from);
        let mut g = Grouping::default();
        g.see(2, "16.384", 3, 4);
        g.see(2, "512", 4, 4);
        let e = g.check("f.csv", &names).unwrap_err().to_string();
        assert!(e.contains("f.csv:3:4") && e.contains("thousands"), "{e}");
        // The same groups beside another decimal: decimals in g.
        g.see(2, "0.981", 5, 4);
        assert!(g.check("f.csv", &names).is_ok());
        // Groups alone (every reading above a thousand) cannot be told: no refusal.
        let mut g = Grouping::default();
        g.see(0, "1.024", 2, 2);
        assert!(g.check("f.csv", &names).is_ok());
    }
}
