//! Label rows as a Parquet file (`bladec annotate -o labels.parquet`): the
//! columns of the JSONL rows, `demo` and `atom` (UTF-8 strings, dictionary
//! encoded), `value` (boolean), `start` and `end` (64-bit frame numbers).
//! The caller hands rows over batch by batch and each batch becomes one row
//! group, so memory holds one batch whatever the number of demos.

use parquet::data_type::{BoolType, ByteArray, ByteArrayType, Int64Type};
use parquet::errors::Result;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use std::io::Write;
use std::sync::Arc;

/// The file's schema, in Parquet's message syntax.
pub const SCHEMA: &str = "message labels {
  REQUIRED BYTE_ARRAY demo (UTF8);
  REQUIRED BYTE_ARRAY atom (UTF8);
  REQUIRED BOOLEAN value;
  REQUIRED INT64 start;
  REQUIRED INT64 end;
}";

/// A row group past this many rows is written out even inside a batch.
const MAX_GROUP_ROWS: usize = 1 << 20;

pub struct LabelWriter<W: Write + Send> {
    file: SerializedFileWriter<W>,
    demo: Vec<ByteArray>,
    atom: Vec<ByteArray>,
    value: Vec<bool>,
    start: Vec<i64>,
    end: Vec<i64>,
}

impl<W: Write + Send> LabelWriter<W> {
    pub fn new(out: W) -> Result<Self> {
        let schema = Arc::new(parse_message_type(SCHEMA)?);
        let props = WriterProperties::builder().set_created_by(format!("bladec {}", env!("CARGO_PKG_VERSION"))).build();
        let file = SerializedFileWriter::new(out, schema, Arc::new(props))?;
        Ok(LabelWriter { file, demo: Vec::new(), atom: Vec::new(), value: Vec::new(), start: Vec::new(), end: Vec::new() })
    }

    /// A demo's id as a column value, made once per demo (cloning it only
    /// counts a reference).
    pub fn demo_value(id: &str) -> ByteArray {
        ByteArray::from(id)
    }

    pub fn row(&mut self, demo: &ByteArray, atom: &str, value: bool, start: u32, end: u32) -> Result<()> {
        self.demo.push(demo.clone());
        self.atom.push(ByteArray::from(atom));
        self.value.push(value);
        self.start.push(start as i64);
        self.end.push(end as i64);
        if self.value.len() >= MAX_GROUP_ROWS {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the rows held as one row group.
    pub fn flush(&mut self) -> Result<()> {
        if self.value.is_empty() {
            return Ok(());
        }
        let mut group = self.file.next_row_group()?;
        let mut i = 0;
        while let Some(mut col) = group.next_column()? {
            match i {
                0 => col.typed::<ByteArrayType>().write_batch(&self.demo, None, None)?,
                1 => col.typed::<ByteArrayType>().write_batch(&self.atom, None, None)?,
                2 => col.typed::<BoolType>().write_batch(&self.value, None, None)?,
                3 => col.typed::<Int64Type>().write_batch(&self.start, None, None)?,
                _ => col.typed::<Int64Type>().write_batch(&self.end, None, None)?,
            };
            col.close()?;
            i += 1;
        }
        group.close()?;
        self.demo.clear();
        self.atom.clear();
        self.value.clear();
        self.start.clear();
        self.end.clear();
        Ok(())
    }

    /// Writes the last rows and the footer; gives back the output.
    pub fn finish(mut self) -> Result<W> {
        self.flush()?;
        self.file.into_inner()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::RowAccessor;

    #[test]
    fn each_flush_is_a_row_group_and_rows_keep_their_order() {
        let path = std::env::temp_dir().join(format!("bladec-label-parquet-{}.parquet", std::process::id()));
        let file = std::fs::File::create(&path).expect("temp file");
        let mut w = LabelWriter::new(file).expect("writer");
        let (a, b) = (LabelWriter::<std::fs::File>::demo_value("a"), LabelWriter::<std::fs::File>::demo_value("b, \"quoted\""));
        w.row(&a, "(p x)", true, 0, 4).expect("row");
        w.row(&a, "(q x y)", false, 2, 2).expect("row");
        w.flush().expect("first group");
        w.flush().expect("an empty flush writes nothing");
        w.row(&b, "(p é)", false, 7, u32::MAX).expect("row");
        w.finish().expect("footer");
        let reader = SerializedFileReader::new(std::fs::File::open(&path).expect("written")).expect("readable");
        assert_eq!(reader.metadata().num_row_groups(), 2);
        let rows: Vec<(String, String, bool, i64, i64)> = reader
            .get_row_iter(None)
            .expect("rows")
            .map(|r| {
                let r = r.expect("row");
                (
                    r.get_string(0).expect("demo").clone(),
                    r.get_string(1).expect("atom").clone(),
                    r.get_bool(2).expect("value"),
                    r.get_long(3).expect("start"),
                    r.get_long(4).expect("end"),
                )
            })
            .collect();
        let _ = std::fs::remove_file(&path);
        assert_eq!(
            rows,
            [
                ("a".into(), "(p x)".into(), true, 0, 4),
                ("a".into(), "(q x y)".into(), false, 2, 2),
                ("b, \"quoted\"".into(), "(p é)".into(), false, 7, u32::MAX as i64)
            ]
        );
    }
}
