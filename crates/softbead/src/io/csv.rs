//! CSV tables written a whole row at a time.
//!
//! [`CsvWriter`] writes the header line once, then one complete line per call and
//! flushes it, so a table being written (`series.csv` during a run) can be read at
//! any moment and ends on a whole row if the run is killed. Numbers are written in
//! the shortest text that reads back to the same `f64` ([`super::push_shortest`]);
//! counts as integers. Fields are quoted (RFC 4180) only when they must be.
//! [`read_csv`] reads such a table back, for tests and for plotting.

use super::push_shortest;
use std::io::{self, Write};

/// One field of a row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CsvValue<'a> {
    /// A real number, shortest round-trip text.
    Float(f64),
    /// A count or index, written without decimals.
    Int(i64),
    /// Text, quoted if it holds a comma, quote or line break.
    Text(&'a str),
}

impl From<f64> for CsvValue<'_> {
    fn from(x: f64) -> Self {
        CsvValue::Float(x)
    }
}

impl From<i64> for CsvValue<'_> {
    fn from(x: i64) -> Self {
        CsvValue::Int(x)
    }
}

impl From<usize> for CsvValue<'_> {
    fn from(x: usize) -> Self {
        CsvValue::Int(x as i64)
    }
}

impl<'a> From<&'a str> for CsvValue<'a> {
    fn from(x: &'a str) -> Self {
        CsvValue::Text(x)
    }
}

/// A table writer with a fixed set of columns.
pub struct CsvWriter<W: Write> {
    out: W,
    num_columns: usize,
    line: String,
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header line and returns the writer.
    pub fn new(out: W, columns: &[&str]) -> io::Result<Self> {
        let mut w = CsvWriter::continuing(out, columns.len());
        for (i, c) in columns.iter().enumerate() {
            w.separator(i);
            push_text(&mut w.line, c);
        }
        w.end_line()?;
        Ok(w)
    }

    /// A writer that appends rows of `num_columns` fields to a table whose header
    /// is already written (a resumed run).
    pub fn continuing(out: W, num_columns: usize) -> Self {
        assert!(num_columns > 0, "a CSV table needs at least one column");
        CsvWriter {
            out,
            num_columns,
            line: String::with_capacity(32 * num_columns),
        }
    }

    /// Number of columns.
    pub fn num_columns(&self) -> usize {
        self.num_columns
    }

    /// Writes one row of numbers (integral values print without decimals).
    pub fn row(&mut self, values: &[f64]) -> io::Result<()> {
        self.check(values.len());
        for (i, &v) in values.iter().enumerate() {
            self.separator(i);
            push_shortest(&mut self.line, v);
        }
        self.end_line()
    }

    /// Writes one row of mixed fields.
    pub fn row_values(&mut self, values: &[CsvValue<'_>]) -> io::Result<()> {
        self.check(values.len());
        for (i, v) in values.iter().enumerate() {
            self.separator(i);
            match *v {
                CsvValue::Float(x) => push_shortest(&mut self.line, x),
                CsvValue::Int(n) => {
                    use std::fmt::Write as _;
                    let _ = write!(self.line, "{n}");
                }
                CsvValue::Text(s) => push_text(&mut self.line, s),
            }
        }
        self.end_line()
    }

    /// The underlying writer.
    pub fn into_inner(self) -> W {
        self.out
    }

    fn check(&self, n: usize) {
        assert_eq!(
            n, self.num_columns,
            "CSV row has {n} fields, the table {}",
            self.num_columns
        );
    }

    fn separator(&mut self, i: usize) {
        if i > 0 {
            self.line.push(',');
        }
    }

    fn end_line(&mut self) -> io::Result<()> {
        self.line.push('\n');
        let result = self
            .out
            .write_all(self.line.as_bytes())
            .and_then(|_| self.out.flush());
        self.line.clear();
        result
    }
}

fn push_text(line: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        line.push('"');
        for ch in s.chars() {
            if ch == '"' {
                line.push('"');
            }
            line.push(ch);
        }
        line.push('"');
    } else {
        line.push_str(s);
    }
}

/// Why a CSV text could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CsvError {
    /// The text has no header line.
    #[error("empty CSV table")]
    Empty,
    /// A row has a different number of fields than the header.
    #[error("line {line}: {found} fields, the header has {expected}")]
    FieldCount {
        /// One-based line number.
        line: usize,
        /// Fields in the header.
        expected: usize,
        /// Fields in this row.
        found: usize,
    },
    /// A quoted field is not closed.
    #[error("line {line}: unterminated quoted field")]
    Unterminated {
        /// One-based line where the field starts.
        line: usize,
    },
    /// A field that should be a number is not one.
    #[error("line {line}, column {column:?}: {text:?} is not a number")]
    NotANumber {
        /// One-based line number.
        line: usize,
        /// The column's header.
        column: String,
        /// The field's text.
        text: String,
    },
}

/// A table read as text: the header and the records, each with the header's length.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvRecords {
    /// Column names.
    pub header: Vec<String>,
    /// The rows' fields, unquoted.
    pub rows: Vec<Vec<String>>,
    /// One-based line number where each row starts.
    lines: Vec<usize>,
}

/// A numeric table: the header and the rows of numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTable {
    /// Column names.
    pub header: Vec<String>,
    /// The rows, each with the header's length.
    pub rows: Vec<Vec<f64>>,
}

impl CsvTable {
    /// Index of column `name`.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// All values of column `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.column_index(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

/// Reads a table of numbers (every field below the header must parse as `f64`;
/// `NaN` and `inf` do). An empty last line is allowed; blank lines are skipped.
pub fn read_csv(text: &str) -> Result<CsvTable, CsvError> {
    let records = read_csv_records(text)?;
    let mut rows = Vec::with_capacity(records.rows.len());
    for (row, &line) in records.rows.iter().zip(&records.lines) {
        let numbers = row
            .iter()
            .enumerate()
            .map(|(i, t)| {
                t.trim().parse::<f64>().map_err(|_| CsvError::NotANumber {
                    line,
                    column: records.header[i].clone(),
                    text: t.clone(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        rows.push(numbers);
    }
    Ok(CsvTable {
        header: records.header,
        rows,
    })
}

/// Reads a table of text fields (RFC 4180 quoting; `\n` or `\r\n` line ends).
pub fn read_csv_records(text: &str) -> Result<CsvRecords, CsvError> {
    let mut records: Vec<(usize, Vec<String>)> = Vec::new();
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut chars = text.chars().peekable();
    let mut line = 1;
    let mut record_line = 1;
    let mut blank = true;
    while let Some(ch) = chars.next() {
        match ch {
            '"' if field.is_empty() => {
                blank = false;
                let start = line;
                loop {
                    match chars.next() {
                        None => return Err(CsvError::Unterminated { line: start }),
                        Some('"') if chars.peek() == Some(&'"') => {
                            chars.next();
                            field.push('"');
                        }
                        Some('"') => break,
                        Some(c) => {
                            if c == '\n' {
                                line += 1;
                            }
                            field.push(c);
                        }
                    }
                }
            }
            ',' => {
                blank = false;
                fields.push(std::mem::take(&mut field));
            }
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' => {
                if !blank {
                    fields.push(std::mem::take(&mut field));
                    records.push((record_line, std::mem::take(&mut fields)));
                }
                line += 1;
                record_line = line;
                blank = true;
            }
            c => {
                blank = false;
                field.push(c);
            }
        }
    }
    if !blank {
        fields.push(field);
        records.push((record_line, fields));
    }
    let mut records = records.into_iter();
    let (_, header) = records.next().ok_or(CsvError::Empty)?;
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    for (line, row) in records {
        if row.len() != header.len() {
            return Err(CsvError::FieldCount {
                line,
                expected: header.len(),
                found: row.len(),
            });
        }
        rows.push(row);
        lines.push(line);
    }
    Ok(CsvRecords {
        header,
        rows,
        lines,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts the flushes, to check that each row is flushed whole.
    struct Recorder {
        text: Vec<u8>,
        flushed_at: Vec<usize>,
    }

    impl Write for Recorder {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            self.text.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            self.flushed_at.push(self.text.len());
            Ok(())
        }
    }

    #[test]
    fn header_once_then_whole_flushed_rows() {
        let rec = Recorder {
            text: Vec::new(),
            flushed_at: Vec::new(),
        };
        let mut w = CsvWriter::new(rec, &["step", "strain", "D"]).unwrap();
        w.row(&[0.0, 0.0, 0.0]).unwrap();
        w.row_values(&[CsvValue::Int(1), 0.1.into(), (1.0f64 / 3.0).into()])
            .unwrap();
        w.row(&[2.0, 1e-7, -2.5e20]).unwrap();
        let rec = w.into_inner();
        let text = String::from_utf8(rec.text).unwrap();
        assert_eq!(
            text,
            "step,strain,D\n0,0,0\n1,0.1,0.3333333333333333\n2,1e-7,-2.5e20\n"
        );
        // A flush after the header and after each row, each at a line end.
        assert_eq!(rec.flushed_at.len(), 4);
        assert!(rec
            .flushed_at
            .iter()
            .all(|&n| text.as_bytes()[n - 1] == b'\n'));
    }

    #[test]
    fn numbers_read_back_bit_for_bit() {
        let values = [
            0.1 + 0.2,
            -1.0 / 7.0,
            6.02214076e23,
            1.5e-300,
            42.0,
            f64::INFINITY,
        ];
        let mut w = CsvWriter::new(Vec::new(), &["a", "b", "c", "d", "e", "f"]).unwrap();
        w.row(&values).unwrap();
        w.row(&values.map(|x| -x)).unwrap();
        let text = String::from_utf8(w.into_inner()).unwrap();
        let table = read_csv(&text).unwrap();
        assert_eq!(table.header, ["a", "b", "c", "d", "e", "f"]);
        assert_eq!(table.rows.len(), 2);
        for (read, written) in table.rows[0].iter().zip(values) {
            assert_eq!(read.to_bits(), written.to_bits());
        }
        assert_eq!(table.column("e").unwrap(), vec![42.0, -42.0]);
        assert_eq!(table.column("zz"), None);
    }

    #[test]
    fn nan_is_written_and_read() {
        let mut w = CsvWriter::new(Vec::new(), &["x"]).unwrap();
        w.row(&[f64::NAN]).unwrap();
        let t = read_csv(std::str::from_utf8(&w.into_inner()).unwrap()).unwrap();
        assert!(t.rows[0][0].is_nan());
    }

    #[test]
    fn text_fields_are_quoted_only_when_needed() {
        let mut w = CsvWriter::new(Vec::new(), &["case", "note, quoted", "Ca"]).unwrap();
        w.row_values(&["ca0.1".into(), "said \"hi\",\nthen left".into(), 0.1.into()])
            .unwrap();
        let text = String::from_utf8(w.into_inner()).unwrap();
        assert_eq!(
            text,
            "case,\"note, quoted\",Ca\nca0.1,\"said \"\"hi\"\",\nthen left\",0.1\n"
        );
        let r = read_csv_records(&text).unwrap();
        assert_eq!(r.header, ["case", "note, quoted", "Ca"]);
        assert_eq!(
            r.rows,
            vec![vec!["ca0.1", "said \"hi\",\nthen left", "0.1"]]
        );
    }

    #[test]
    fn continuing_appends_rows_without_a_header() {
        let mut w = CsvWriter::new(Vec::new(), &["step", "D"]).unwrap();
        w.row(&[0.0, 0.5]).unwrap();
        let mut w = CsvWriter::continuing(w.into_inner(), 2);
        w.row(&[1.0, 0.25]).unwrap();
        let t = read_csv(std::str::from_utf8(&w.into_inner()).unwrap()).unwrap();
        assert_eq!(t.rows, vec![vec![0.0, 0.5], vec![1.0, 0.25]]);
    }

    #[test]
    fn reader_errors_name_the_place() {
        assert_eq!(read_csv(""), Err(CsvError::Empty));
        assert_eq!(
            read_csv("a,b\n1,2\n3\n"),
            Err(CsvError::FieldCount {
                line: 3,
                expected: 2,
                found: 1
            })
        );
        assert_eq!(
            read_csv("a,b\r\n1,2\r\n\r\n3,x\r\n"),
            Err(CsvError::NotANumber {
                line: 4,
                column: "b".into(),
                text: "x".into()
            })
        );
        assert_eq!(
            read_csv("a\n\"1\n"),
            Err(CsvError::Unterminated { line: 2 })
        );
        // No final line break, CRLF line ends.
        assert_eq!(read_csv("a,b\r\n1,2").unwrap().rows, vec![vec![1.0, 2.0]]);
    }

    #[test]
    #[should_panic(expected = "CSV row has 1 fields, the table 2")]
    fn a_short_row_is_a_bug() {
        let mut w = CsvWriter::new(Vec::new(), &["a", "b"]).unwrap();
        w.row(&[1.0]).unwrap();
    }
}
