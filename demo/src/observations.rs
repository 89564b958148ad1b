//! What a robot senses during a demo, beside its trace: segmented object
//! point clouds per perceived frame, proprioception and the commanded
//! action per frame, and (for evaluation only) every predicate's ground
//! truth per perceived frame. One definition of the three Parquet files
//! `bladec sim demos` writes and `bladec train` reads (docs/learn.md), and
//! of the classifier input made from a cloud, so training and the runtime
//! see the same numbers.
//!
//! Parquet because the rows are columnar and typed (strings for objects
//! and atoms, fixed-width numbers, a list per cloud), compress well, and
//! open with standard tools (`pandas.read_parquet`, pyarrow, polars,
//! DuckDB) without a schema file beside them. Encoding and decoding work on
//! bytes: this crate does no IO.

use bytes::Bytes;
use parquet::basic::Type as Physical;
use parquet::column::reader::get_typed_column_reader;
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DataType, FloatType, Int32Type};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use std::sync::Arc;

/// Values per stored point: world `x, y, z` (metres) and colour `r, g, b` in `[0, 1]`.
pub const CLOUD_CHANNELS: usize = 6;
/// Values per point of a classifier input: the stored ones and `valid`
/// (1 for a point of the object, 0 when the object has no points).
pub const FEATURE_CHANNELS: usize = CLOUD_CHANNELS + 1;

/// Observation field of an object's current cloud (`cloud/red-block`).
pub const CLOUD_FIELD: &str = "cloud/";
/// Observation field of an object's cloud at the episode's first frame,
/// for predicates relative to the start (pushed, rotated).
pub const START_CLOUD_FIELD: &str = "cloud-start/";

/// One object's segmented cloud at one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectCloud {
    pub object: String,
    /// How many pixels of all cameras fell on the object (0: not seen).
    pub hits: u32,
    /// `n * CLOUD_CHANNELS` values, or none when `hits == 0`.
    pub points: Vec<f32>,
}

/// Every object's cloud at one perceived frame.
#[derive(Clone, Debug, PartialEq)]
pub struct CloudFrame {
    pub frame: u32,
    pub clouds: Vec<ObjectCloud>,
}

/// A ground-truth value of one atom at one perceived frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TruthRow {
    pub frame: u32,
    pub atom: String,
    pub value: bool,
    /// The camera sees every argument (or the atom is about visibility):
    /// what a perception that sees could know.
    pub observable: bool,
}

/// Proprioception and the command of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameRow {
    pub frame: u32,
    /// Gripper `x, y, z, yaw, width, holding` (1 when it holds something).
    pub gripper: [f32; 6],
    /// The command issued at this frame, which produced the next one:
    /// end-effector delta `dx, dy, dz, dyaw` and the finger width asked
    /// for. `None` on the last frame.
    pub command: Option<[f32; 5]>,
    /// Clouds and truth were recorded at this frame.
    pub perceived: bool,
}

/// The classifier input of one cloud: `n` points of `FEATURE_CHANNELS`
/// values (the stored channels and `valid`); zeros when the object was not
/// seen. `points` must hold `n` points or none.
pub fn cloud_feature(cloud: &ObjectCloud, n: usize) -> Result<Vec<f32>, String> {
    let mut out = vec![0.0; n * FEATURE_CHANNELS];
    if cloud.hits == 0 || cloud.points.is_empty() {
        return Ok(out);
    }
    if cloud.points.len() != n * CLOUD_CHANNELS {
        return Err(format!(
            "the cloud of `{}` has {} values; {n} points of {CLOUD_CHANNELS} channels are {}",
            cloud.object,
            cloud.points.len(),
            n * CLOUD_CHANNELS
        ));
    }
    for (dst, src) in out.chunks_mut(FEATURE_CHANNELS).zip(cloud.points.chunks(CLOUD_CHANNELS)) {
        dst[..CLOUD_CHANNELS].copy_from_slice(src);
        dst[CLOUD_CHANNELS] = 1.0;
    }
    Ok(out)
}

/// Schema of `DEMO.clouds.parquet`: a row per object per perceived frame;
/// `points` is the flat `[x, y, z, r, g, b, x, ...]` list.
pub const CLOUDS_SCHEMA: &str = "message clouds {
  REQUIRED INT32 frame (INTEGER(32, false));
  REQUIRED BYTE_ARRAY object (UTF8);
  REQUIRED INT32 hits (INTEGER(32, false));
  REQUIRED group points (LIST) {
    REPEATED group list {
      REQUIRED FLOAT element;
    }
  }
}";

/// Schema of `DEMO.truth.parquet`: a row per atom per perceived frame.
pub const TRUTH_SCHEMA: &str = "message truth {
  REQUIRED INT32 frame (INTEGER(32, false));
  REQUIRED BYTE_ARRAY atom (UTF8);
  REQUIRED BOOLEAN value;
  REQUIRED BOOLEAN observable;
}";

/// Schema of `DEMO.frames.parquet`: a row per frame.
pub const FRAMES_SCHEMA: &str = "message frames {
  REQUIRED INT32 frame (INTEGER(32, false));
  REQUIRED FLOAT x;
  REQUIRED FLOAT y;
  REQUIRED FLOAT z;
  REQUIRED FLOAT yaw;
  REQUIRED FLOAT width;
  REQUIRED FLOAT holding;
  OPTIONAL FLOAT cmd_dx;
  OPTIONAL FLOAT cmd_dy;
  OPTIONAL FLOAT cmd_dz;
  OPTIONAL FLOAT cmd_dyaw;
  OPTIONAL FLOAT cmd_width;
  REQUIRED BOOLEAN perceived;
}";

fn perr(e: parquet::errors::ParquetError) -> String {
    e.to_string()
}

/// One column of a row group to be written: values with their levels.
enum Column {
    I32(Vec<i32>),
    F32(Vec<f32>, Option<Vec<i16>>, Option<Vec<i16>>),
    Str(Vec<ByteArray>),
    Bool(Vec<bool>),
}

fn write(schema: &str, columns: Vec<Column>) -> Result<Vec<u8>, String> {
    let schema = Arc::new(parse_message_type(schema).map_err(perr)?);
    let props = WriterProperties::builder().set_created_by(format!("bladec {}", env!("CARGO_PKG_VERSION"))).build();
    let mut file = SerializedFileWriter::new(Vec::new(), schema, Arc::new(props)).map_err(perr)?;
    let mut group = file.next_row_group().map_err(perr)?;
    let mut columns = columns.into_iter();
    while let Some(mut col) = group.next_column().map_err(perr)? {
        let Some(c) = columns.next() else { return Err("fewer columns than the schema".into()) };
        match c {
            Column::I32(v) => col.typed::<Int32Type>().write_batch(&v, None, None),
            Column::F32(v, d, r) => col.typed::<FloatType>().write_batch(&v, d.as_deref(), r.as_deref()),
            Column::Str(v) => col.typed::<ByteArrayType>().write_batch(&v, None, None),
            Column::Bool(v) => col.typed::<BoolType>().write_batch(&v, None, None),
        }
        .map_err(perr)?;
        col.close().map_err(perr)?;
    }
    group.close().map_err(perr)?;
    file.into_inner().map_err(perr)
}

/// The three levels of one column over all row groups.
struct Read<T> {
    values: Vec<T>,
    def: Vec<i16>,
    rep: Vec<i16>,
}

/// Opens a Parquet file's bytes and checks that its columns are the
/// schema's (names and physical types), so a foreign file is an error
/// rather than a wrong read.
fn open(bytes: Vec<u8>, schema: &str, what: &str) -> Result<SerializedFileReader<Bytes>, String> {
    let reader = SerializedFileReader::new(Bytes::from(bytes)).map_err(|e| format!("not a Parquet file: {e}"))?;
    let want = parse_message_type(schema).map_err(perr)?;
    let want = parquet::schema::types::SchemaDescriptor::new(Arc::new(want));
    let have = reader.metadata().file_metadata().schema_descr();
    let cols = |s: &parquet::schema::types::SchemaDescriptor| -> Vec<(String, Physical)> {
        s.columns().iter().map(|c| (c.path().string(), c.physical_type())).collect()
    };
    if cols(have) != cols(&want) {
        return Err(format!(
            "not a {what} file: its columns are {:?}, expected {:?}",
            cols(have).iter().map(|c| c.0.as_str()).collect::<Vec<_>>(),
            cols(&want).iter().map(|c| c.0.as_str()).collect::<Vec<_>>()
        ));
    }
    Ok(reader)
}

fn column<T: DataType>(reader: &SerializedFileReader<Bytes>, index: usize) -> Result<Read<T::T>, String>
where
    T::T: Clone + Default,
{
    let mut out = Read { values: Vec::new(), def: Vec::new(), rep: Vec::new() };
    for g in 0..reader.num_row_groups() {
        let group = reader.get_row_group(g).map_err(perr)?;
        // `open` checked the physical type, so the typed reader fits.
        let mut col = get_typed_column_reader::<T>(group.get_column_reader(index).map_err(perr)?);
        loop {
            let (records, _, _) = col.read_records(1 << 16, Some(&mut out.def), Some(&mut out.rep), &mut out.values).map_err(perr)?;
            if records == 0 {
                break;
            }
        }
    }
    Ok(out)
}

fn strings(v: Vec<ByteArray>) -> Result<Vec<String>, String> {
    v.into_iter().map(|b| b.as_utf8().map(str::to_string).map_err(|e| format!("a string column is not UTF-8: {e}"))).collect()
}

fn same_len(n: usize, lens: &[usize], what: &str) -> Result<(), String> {
    if lens.iter().any(|&l| l != n) {
        return Err(format!("the {what} file's columns have different lengths"));
    }
    Ok(())
}

/// `DEMO.clouds.parquet` of these frames.
pub fn encode_clouds(frames: &[CloudFrame]) -> Result<Vec<u8>, String> {
    let (mut frame, mut object, mut hits) = (Vec::new(), Vec::new(), Vec::new());
    let (mut values, mut def, mut rep) = (Vec::new(), Vec::new(), Vec::new());
    for f in frames {
        for c in &f.clouds {
            frame.push(f.frame as i32);
            object.push(ByteArray::from(c.object.as_str()));
            hits.push(c.hits as i32);
            if c.points.is_empty() {
                // An empty list: one level pair and no value.
                def.push(0);
                rep.push(0);
            }
            for (k, &x) in c.points.iter().enumerate() {
                values.push(x);
                def.push(1);
                rep.push(if k == 0 { 0 } else { 1 });
            }
        }
    }
    write(CLOUDS_SCHEMA, vec![Column::I32(frame), Column::Str(object), Column::I32(hits), Column::F32(values, Some(def), Some(rep))])
}

/// Reads `DEMO.clouds.parquet`: frames in file order, rows grouped by frame.
pub fn decode_clouds(bytes: Vec<u8>) -> Result<Vec<CloudFrame>, String> {
    let r = open(bytes, CLOUDS_SCHEMA, "clouds")?;
    let frame = column::<Int32Type>(&r, 0)?.values;
    let object = strings(column::<ByteArrayType>(&r, 1)?.values)?;
    let hits = column::<Int32Type>(&r, 2)?.values;
    same_len(frame.len(), &[object.len(), hits.len()], "clouds")?;
    let points = column::<FloatType>(&r, 3)?;
    // Split the flat values into rows by repetition level 0.
    let mut rows: Vec<Vec<f32>> = Vec::with_capacity(frame.len());
    let mut next = points.values.into_iter();
    for (&d, &rp) in points.def.iter().zip(&points.rep) {
        if rp == 0 {
            rows.push(Vec::new());
        }
        if d == 1 {
            let (Some(row), Some(x)) = (rows.last_mut(), next.next()) else { return Err("the clouds file's point lists are malformed".into()) };
            row.push(x);
        }
    }
    same_len(frame.len(), &[rows.len()], "clouds")?;
    let mut out: Vec<CloudFrame> = Vec::new();
    for (((f, o), h), p) in frame.into_iter().zip(object).zip(hits).zip(rows) {
        let cloud = ObjectCloud { object: o, hits: h as u32, points: p };
        match out.last_mut() {
            Some(last) if last.frame == f as u32 => last.clouds.push(cloud),
            _ => out.push(CloudFrame { frame: f as u32, clouds: vec![cloud] }),
        }
    }
    Ok(out)
}

/// `DEMO.truth.parquet` of these rows.
pub fn encode_truth(rows: &[TruthRow]) -> Result<Vec<u8>, String> {
    write(
        TRUTH_SCHEMA,
        vec![
            Column::I32(rows.iter().map(|r| r.frame as i32).collect()),
            Column::Str(rows.iter().map(|r| ByteArray::from(r.atom.as_str())).collect()),
            Column::Bool(rows.iter().map(|r| r.value).collect()),
            Column::Bool(rows.iter().map(|r| r.observable).collect()),
        ],
    )
}

pub fn decode_truth(bytes: Vec<u8>) -> Result<Vec<TruthRow>, String> {
    let r = open(bytes, TRUTH_SCHEMA, "truth")?;
    let frame = column::<Int32Type>(&r, 0)?.values;
    let atom = strings(column::<ByteArrayType>(&r, 1)?.values)?;
    let value = column::<BoolType>(&r, 2)?.values;
    let observable = column::<BoolType>(&r, 3)?.values;
    same_len(frame.len(), &[atom.len(), value.len(), observable.len()], "truth")?;
    Ok(frame.into_iter().zip(atom).zip(value).zip(observable).map(|(((f, a), v), o)| TruthRow { frame: f as u32, atom: a, value: v, observable: o }).collect())
}

/// `DEMO.frames.parquet` of these rows.
pub fn encode_frames(rows: &[FrameRow]) -> Result<Vec<u8>, String> {
    let mut columns = vec![Column::I32(rows.iter().map(|r| r.frame as i32).collect())];
    for k in 0..6 {
        columns.push(Column::F32(rows.iter().map(|r| r.gripper[k]).collect(), None, None));
    }
    for k in 0..5 {
        let values = rows.iter().filter_map(|r| r.command.map(|c| c[k])).collect();
        let def = rows.iter().map(|r| r.command.is_some() as i16).collect();
        columns.push(Column::F32(values, Some(def), None));
    }
    columns.push(Column::Bool(rows.iter().map(|r| r.perceived).collect()));
    write(FRAMES_SCHEMA, columns)
}

pub fn decode_frames(bytes: Vec<u8>) -> Result<Vec<FrameRow>, String> {
    let r = open(bytes, FRAMES_SCHEMA, "frames")?;
    let frame = column::<Int32Type>(&r, 0)?.values;
    let n = frame.len();
    let mut gripper = Vec::new();
    for k in 1..=6 {
        let c = column::<FloatType>(&r, k)?.values;
        same_len(n, &[c.len()], "frames")?;
        gripper.push(c);
    }
    let mut command: Vec<Vec<Option<f32>>> = Vec::new();
    for k in 7..=11 {
        let c = column::<FloatType>(&r, k)?;
        let mut values = c.values.into_iter();
        let col: Vec<Option<f32>> = c.def.iter().map(|&d| if d == 1 { values.next() } else { None }).collect();
        same_len(n, &[col.len()], "frames")?;
        command.push(col);
    }
    let perceived = column::<BoolType>(&r, 12)?.values;
    same_len(n, &[perceived.len()], "frames")?;
    Ok((0..n)
        .map(|i| {
            let c: Vec<Option<f32>> = command.iter().map(|col| col[i]).collect();
            let command = c.iter().all(Option::is_some).then(|| [0, 1, 2, 3, 4].map(|k| c[k].unwrap_or_default()));
            FrameRow { frame: frame[i] as u32, gripper: [0, 1, 2, 3, 4, 5].map(|k| gripper[k][i]), command, perceived: perceived[i] }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cloud(object: &str, points: Vec<f32>) -> ObjectCloud {
        ObjectCloud { object: object.into(), hits: (points.len() / CLOUD_CHANNELS) as u32 * 3, points }
    }

    #[test]
    fn clouds_round_trip_with_empty_ones() {
        let frames = vec![
            CloudFrame { frame: 0, clouds: vec![cloud("a", vec![0.5; 12]), cloud("b", vec![])] },
            CloudFrame { frame: 10, clouds: vec![cloud("b", (0..12).map(|k| k as f32).collect()), cloud("é", vec![])] },
        ];
        assert_eq!(decode_clouds(encode_clouds(&frames).expect("encodes")).expect("decodes"), frames);
    }

    #[test]
    fn truth_and_frames_round_trip() {
        let truth = vec![
            TruthRow { frame: 0, atom: "(is-open drawer)".into(), value: true, observable: true },
            TruthRow { frame: 4, atom: "(is-in red-block drawer)".into(), value: false, observable: false },
        ];
        assert_eq!(decode_truth(encode_truth(&truth).expect("encodes")).expect("decodes"), truth);
        let frames = vec![
            FrameRow { frame: 0, gripper: [0.1, 0.2, 0.3, 0.0, 0.08, 0.0], command: Some([0.01, 0.0, -0.01, 0.0, 0.08]), perceived: true },
            FrameRow { frame: 1, gripper: [0.11, 0.2, 0.29, 0.0, 0.08, 1.0], command: None, perceived: false },
        ];
        assert_eq!(decode_frames(encode_frames(&frames).expect("encodes")).expect("decodes"), frames);
    }

    #[test]
    fn foreign_files_are_errors() {
        let truth = encode_truth(&[]).expect("encodes");
        let e = decode_clouds(truth).expect_err("a truth file is no clouds file");
        assert!(e.starts_with("not a clouds file: its columns are [\"frame\", \"atom\", \"value\", \"observable\"]"), "{e}");
        assert!(decode_truth(b"PAR1 not really".to_vec()).expect_err("garbage").starts_with("not a Parquet file"));
    }

    #[test]
    fn a_feature_marks_real_points_valid() {
        let c = cloud("a", vec![1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 4.0, 5.0, 6.0, 0.4, 0.5, 0.6]);
        assert_eq!(cloud_feature(&c, 2).expect("fits"), vec![1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 1.0, 4.0, 5.0, 6.0, 0.4, 0.5, 0.6, 1.0]);
        assert_eq!(cloud_feature(&cloud("b", vec![]), 2).expect("empty"), vec![0.0; 14]);
        assert!(cloud_feature(&c, 3).expect_err("wrong size").contains("has 12 values; 3 points of 6 channels are 18"));
    }

    proptest! {
        #[test]
        fn any_clouds_round_trip(rows in proptest::collection::vec((0u32..1000, "[a-z-]{1,12}", 0usize..4), 0..20)) {
            let mut frames: Vec<CloudFrame> = Vec::new();
            for (k, (f, name, n)) in rows.into_iter().enumerate() {
                let frame = frames.last().map_or(f, |l| l.frame + 1 + f % 3);
                let c = cloud(&name, (0..n * CLOUD_CHANNELS).map(|i| (i * 7 + k) as f32 * 0.01).collect());
                frames.push(CloudFrame { frame, clouds: vec![c] });
            }
            prop_assert_eq!(decode_clouds(encode_clouds(&frames).expect("encodes")).expect("decodes"), frames);
        }

        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
            let _ = decode_clouds(bytes.clone());
            let _ = decode_truth(bytes.clone());
            let _ = decode_frames(bytes);
        }
    }
}
