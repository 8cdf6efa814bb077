//! Results as tables: the columnar [`Table`] every result has ([`Tabular`]), written as CSV,
//! and the checked JSON writer ([`to_json`]). The server's downloads and the CLI's output
//! both write through here, so their columns and numbers cannot drift.
//!
//! A CSV file has one header row whose column names carry their unit (`time_s`,
//! `motor1_acceleration_rad_s2`), numbers in the shortest form that reads back to the same
//! `f64` (ryu), text quoted as RFC 4180 asks where needed (the `csv` crate's writer), and no
//! NaN: a non-finite number anywhere, in a table or in a JSON value, is a
//! [`TableError::NonFinite`] that names where, never a silent `null` or `NaN` cell.

use std::io;

use serde::Serialize;
use thiserror::Error;

mod finite;
mod results;

pub use finite::first_non_finite;

/// Why a result could not be written.
#[derive(Debug, Error)]
pub enum TableError {
    /// The computation produced a NaN or an infinity at `path` (`gamma[3]`,
    /// `trajectory.acceleration[0][17]`).
    #[error("the computation produced a non-finite number at `{path}`")]
    NonFinite { path: String },
    /// A column is not as long as the first one: a defect of the result, not of the input.
    #[error("column {column} has {rows} rows, expected {expected}")]
    Ragged {
        column: String,
        rows: usize,
        expected: usize,
    },
    /// The output could not be written.
    #[error("writing the table: {0}")]
    Io(#[from] io::Error),
}

/// A result that reads as a table: `name` makes the download's filename
/// (`cmdshape-{name}.csv`).
pub trait Tabular {
    fn name(&self) -> &'static str;
    fn table(&self) -> Result<Table, TableError>;
}

/// One column: numbers or text.
#[derive(Debug, Clone)]
pub enum Column {
    Num(Vec<f64>),
    /// Optional numbers: `None` is an empty cell.
    OptNum(Vec<Option<f64>>),
    Text(Vec<String>),
}

impl Column {
    fn len(&self) -> usize {
        match self {
            Column::Num(v) => v.len(),
            Column::OptNum(v) => v.len(),
            Column::Text(v) => v.len(),
        }
    }
}

/// A table built column by column, written row by row.
#[derive(Debug, Clone, Default)]
pub struct Table {
    header: Vec<String>,
    columns: Vec<Column>,
}

impl Table {
    pub fn new() -> Self {
        Table::default()
    }

    /// Append a column of numbers.
    pub fn num(mut self, name: impl Into<String>, values: Vec<f64>) -> Self {
        self.push(name, Column::Num(values));
        self
    }

    /// Append a column of text.
    pub fn text(mut self, name: impl Into<String>, values: Vec<String>) -> Self {
        self.push(name, Column::Text(values));
        self
    }

    pub fn push(&mut self, name: impl Into<String>, column: Column) {
        self.header.push(name.into());
        self.columns.push(column);
    }

    /// The column names, in order.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// Rows: the length of the first column.
    pub fn rows(&self) -> usize {
        self.columns.first().map(Column::len).unwrap_or(0)
    }

    /// Every column must have the same length and every number must be finite.
    pub fn check(&self) -> Result<(), TableError> {
        let rows = self.rows();
        for (name, c) in self.header.iter().zip(&self.columns) {
            if c.len() != rows {
                return Err(TableError::Ragged {
                    column: name.clone(),
                    rows: c.len(),
                    expected: rows,
                });
            }
            let bad = match c {
                Column::Num(v) => v.iter().position(|x| !x.is_finite()),
                Column::OptNum(v) => v.iter().position(|x| x.is_some_and(|x| !x.is_finite())),
                Column::Text(_) => None,
            };
            if let Some(r) = bad {
                return Err(TableError::NonFinite {
                    path: format!("{name}[{r}]"),
                });
            }
        }
        Ok(())
    }

    /// Write the table as CSV (the `csv` crate: `\n` after each row, a field quoted only
    /// where RFC 4180 needs it), header row first, numbers in ryu's shortest form.
    /// [`Table::check`] it first: an unchecked table with a short column panics, one with a
    /// NaN writes it.
    pub fn write_csv(&self, out: &mut impl io::Write) -> io::Result<()> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(&self.header).map_err(into_io)?;
        let mut buf = ryu::Buffer::new();
        for r in 0..self.rows() {
            for c in &self.columns {
                let cell: &[u8] = match c {
                    Column::Num(v) => buf.format_finite(v[r]).as_bytes(),
                    Column::OptNum(v) => match v[r] {
                        Some(x) => buf.format_finite(x).as_bytes(),
                        None => b"",
                    },
                    Column::Text(v) => v[r].as_bytes(),
                };
                w.write_field(cell).map_err(into_io)?;
            }
            w.write_record(std::iter::empty::<&[u8]>())
                .map_err(into_io)?;
        }
        w.flush()
    }

    /// The CSV text of the table, checked.
    pub fn to_csv(&self) -> Result<Vec<u8>, TableError> {
        self.check()?;
        let mut out = Vec::with_capacity(self.rows() * self.columns.len() * 12 + 64);
        self.write_csv(&mut out)?;
        Ok(out)
    }
}

/// The I/O error inside a CSV error as it was (a client that left stays a `BrokenPipe`).
fn into_io(e: csv::Error) -> io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        other => io::Error::other(format!("{other:?}")),
    }
}

/// The JSON text of `value`, refused if it holds a non-finite number anywhere (serde_json
/// would write it as `null`).
pub fn to_json<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>, TableError> {
    check_json(value)?;
    serde_json::to_vec(value).map_err(|e| TableError::Io(io::Error::other(e)))
}

/// [`TableError::NonFinite`] at the first non-finite number of `value`, if there is one.
pub fn check_json<T: Serialize + ?Sized>(value: &T) -> Result<(), TableError> {
    match first_non_finite(value) {
        Some(path) => Err(TableError::NonFinite { path }),
        None => Ok(()),
    }
}
