//! # Float statistics that every Parquet reader can use
//!
//! arrow-rs `parquet` 60 declares the column order of every float column as
//! `IEEE_754_TOTAL_ORDER` (parquet-format 2.12), with no option to choose another
//! (`ColumnOrder::column_order_for_type`). A reader must ignore min/max statistics in a
//! column order it does not know, and pyarrow 26.0.1 and DuckDB 2.0.1 do not know this one:
//! they ignored the min/max of `t`, `x`, `z`, `vx` and `vz`, so they could not skip a row
//! group by `t` (docs/data-model.md).
//!
//! After a file is written, [`declare_type_defined_order`] declares those columns in the
//! type-defined order (`TYPE_DEFINED_ORDER`, signed comparison of floats), which every
//! Parquet reader knows. The footer is rewritten in place and keeps its length. In the
//! Thrift compact encoding of `FileMetaData` (field 7, `list<ColumnOrder>`), each element
//! of that list is a union of one empty struct: three bytes, `0x1C 00 00` for
//! `TYPE_ORDER` (field 1) and `0x2C 00 00` for `IEEE_754_TOTAL_ORDER` (field 2). Only the
//! field byte changes, so no offset in the file moves. The list is the footer's last field,
//! so it is found from the end, and every byte around it is checked against the order
//! list the file's own metadata reports before one is changed.
//!
//! **Why the statistics stay true.** The writer computes min and max in the total order and
//! leaves NaN out of them (it counts NaN apart, in `nan_count`), as writers of the
//! type-defined order do. Without NaN the two orders agree on every pair of values except
//! −0 and +0, and the type-defined order's reading rules already allow for those: a min of
//! +0 may hide −0, and a max of −0 may hide +0. Only a row group holding nothing but NaN
//! gets NaN as its min and max; a NaN there may be negative (0/0 on x86-64 is), and a
//! type-defined reader that compares it as a number could skip rows it needs. So a column
//! keeps the total order if any row group's min or max is NaN.
//!
//! ## References
//! - Apache Parquet format, `parquet.thrift`: `FileMetaData.column_orders`, `ColumnOrder`
//!   and the reading rules for float statistics (parquet-format 2.12).
//! - Apache Thrift, compact protocol specification (`doc/specs/thrift-compact-protocol.md`):
//!   field headers `delta << 4 | type`, list headers, struct stop byte `0x00`.

use std::fs::File;
use std::io::{self, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::Path;

use parquet::arrow::ArrowWriter;
use parquet::basic::ColumnOrder;
use parquet::file::metadata::{ParquetMetaData, ParquetMetaDataReader};
use parquet::file::statistics::Statistics;

use super::error::{Result, StoreError};

/// Thrift compact type id of a struct (a union is encoded as a struct).
const STRUCT: u8 = 0x0C;
/// Thrift compact type id of a list.
const LIST: u8 = 0x09;

/// Finish the Parquet file `w` writes at `path` (a temporary name): write its footer,
/// flush it, and declare its NaN-free float columns in the type-defined order
/// ([`declare_type_defined_order`]). Every Parquet file the store writes ends here.
pub fn close(w: ArrowWriter<BufWriter<File>>, path: &Path) -> Result<BufWriter<File>> {
    let mut inner = w.into_inner().map_err(|e| StoreError::ParquetWrite {
        path: path.to_path_buf(),
        source: e,
    })?;
    inner.flush().map_err(|e| StoreError::io(path, e))?;
    declare_type_defined_order(inner.get_ref()).map_err(|e| StoreError::io(path, e))?;
    Ok(inner)
}

/// In a finished Parquet file, declare every NaN-free float column whose order is
/// `IEEE_754_TOTAL_ORDER` in the type-defined order instead (module docs). Returns how many
/// columns changed. A file without such a column is left untouched. The file must be open
/// for reading and writing, with everything written (flushed). An error means the footer
/// does not look as `parquet` 60 writes it; the file is then unchanged.
pub fn declare_type_defined_order(file: &File) -> io::Result<usize> {
    let md = ParquetMetaDataReader::new()
        .parse_and_finish(file)
        .map_err(io::Error::other)?;
    let Some(orders) = md.file_metadata().column_orders() else {
        return Ok(0);
    };
    let fix: Vec<usize> = (0..orders.len())
        .filter(|&j| orders[j] == ColumnOrder::IEEE_754_TOTAL_ORDER && nan_free(&md, j))
        .collect();
    if fix.is_empty() {
        return Ok(0);
    }
    let expected = order_list_tail(orders)?;
    let mut f = file;
    let len = f.seek(SeekFrom::End(0))?;
    let mut end = [0u8; 8];
    f.seek(SeekFrom::End(-8))?;
    f.read_exact(&mut end)?;
    if &end[4..] != b"PAR1" {
        return Err(io::Error::other("no Parquet magic at the end of the file"));
    }
    let meta_len = u64::from(u32::from_le_bytes([end[0], end[1], end[2], end[3]]));
    // The field header of the order list, then the list (`expected`), then the struct stop
    // that ends the footer.
    let span = expected.len() as u64 + 2;
    if meta_len < span || len < meta_len + 8 {
        return Err(io::Error::other("footer shorter than its column orders"));
    }
    let start = len - 8 - span;
    let mut tail = vec![0u8; span as usize];
    f.seek(SeekFrom::Start(start))?;
    f.read_exact(&mut tail)?;
    if tail.pop() != Some(0) {
        return Err(io::Error::other("footer does not end with a struct stop"));
    }
    patch_tail(&mut tail, &expected, orders.len(), &fix)?;
    f.seek(SeekFrom::Start(start))?;
    f.write_all(&tail)?;
    f.flush()?;
    Ok(fix.len())
}

/// Check that `tail` (the footer's last bytes before its struct stop, from the field
/// header of `column_orders` on) is a field header of a list followed by `expected`
/// ([`order_list_tail`] of `n` orders), then set the columns `fix` to the type-defined
/// order. On an error `tail` is unchanged.
fn patch_tail(tail: &mut [u8], expected: &[u8], n: usize, fix: &[usize]) -> io::Result<()> {
    let field_header = tail[0];
    if field_header & 0x0F != LIST || field_header >> 4 == 0 || tail[1..] != expected[..] {
        return Err(io::Error::other(
            "footer's column orders are not where parquet 60 writes them",
        ));
    }
    // The first element follows the field header and the list header.
    let first = 1 + (expected.len() - 3 * n);
    for &j in fix {
        tail[first + 3 * j] = (1 << 4) | STRUCT;
    }
    Ok(())
}

/// Whether no row group's min or max of column `j` is NaN (no statistics: nothing to
/// mislead a reader).
fn nan_free(md: &ParquetMetaData, j: usize) -> bool {
    fn no_nan<T: Copy + Into<f64>>(min: Option<&T>, max: Option<&T>) -> bool {
        [min, max]
            .into_iter()
            .flatten()
            .all(|v| !(*v).into().is_nan())
    }
    md.row_groups()
        .iter()
        .all(|rg| match rg.column(j).statistics() {
            None => true,
            Some(Statistics::Double(s)) => no_nan(s.min_opt(), s.max_opt()),
            Some(Statistics::Float(s)) => no_nan(s.min_opt(), s.max_opt()),
            Some(_) => false,
        })
}

/// The bytes `parquet` 60 writes for `orders`, from the list header to the last element:
/// list header (`n << 4 | struct` below 15 elements, else `0xF0 | struct` and the varint
/// `n`), then per element its field header, the empty struct's stop and the union's stop.
fn order_list_tail(orders: &[ColumnOrder]) -> io::Result<Vec<u8>> {
    let n = orders.len();
    let mut out = Vec::with_capacity(6 + 3 * n);
    if n < 15 {
        out.push(((n as u8) << 4) | STRUCT);
    } else {
        out.push(0xF0 | STRUCT);
        let mut v = n as u64;
        loop {
            let b = (v & 0x7F) as u8;
            v >>= 7;
            if v == 0 {
                out.push(b);
                break;
            }
            out.push(b | 0x80);
        }
    }
    for o in orders {
        let id: u8 = match o {
            ColumnOrder::TYPE_DEFINED_ORDER(_) => 1,
            ColumnOrder::IEEE_754_TOTAL_ORDER => 2,
            ColumnOrder::INT96_TIMESTAMP_ORDER => 3,
            other => return Err(io::Error::other(format!("column order {other} not known"))),
        };
        out.extend_from_slice(&[(id << 4) | STRUCT, 0, 0]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow::array::{Float32Array, Float64Array, Int64Array, RecordBatch};
    use arrow::datatypes::{DataType, Field, Schema};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::basic::SortOrder;
    use parquet::file::properties::WriterProperties;
    use std::sync::Arc;

    fn temp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("frostbed-footer-{}-{name}", std::process::id()))
    }

    /// Columns `t` (f64), `id` (i64), `v` (f32) and `bad` (f64, only NaN in its second
    /// row group of 4 rows), then `extra` f64 columns (to test the long list header).
    fn write(path: &std::path::Path, extra: usize) -> RecordBatch {
        let mut fields = vec![
            Field::new("t", DataType::Float64, false),
            Field::new("id", DataType::Int64, false),
            Field::new("v", DataType::Float32, false),
            Field::new("bad", DataType::Float64, false),
        ];
        let rows = 8;
        let mut cols: Vec<arrow::array::ArrayRef> = vec![
            Arc::new(Float64Array::from_iter_values(
                (0..rows).map(|i| i as f64 * 0.5),
            )),
            Arc::new(Int64Array::from_iter_values(0..rows as i64)),
            Arc::new(Float32Array::from_iter_values(
                (0..rows).map(|i| -(i as f32)),
            )),
            Arc::new(Float64Array::from_iter_values((0..rows).map(|i| {
                if i >= 4 {
                    // Negative NaN, as 0/0 gives on x86-64, filling the second row group:
                    // its min and max are NaN.
                    -f64::NAN
                } else {
                    i as f64
                }
            }))),
        ];
        for k in 0..extra {
            fields.push(Field::new(format!("e{k}"), DataType::Float64, false));
            cols.push(Arc::new(Float64Array::from_iter_values(
                (0..rows).map(|i| (i * k) as f64),
            )));
        }
        let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), cols).unwrap();
        let props = WriterProperties::builder()
            .set_max_row_group_row_count(Some(4))
            .build();
        let f = File::create(path).unwrap();
        let mut w = ArrowWriter::try_new(f, batch.schema(), Some(props)).unwrap();
        w.write(&batch).unwrap();
        w.close().unwrap();
        batch
    }

    fn orders(path: &std::path::Path) -> Vec<ColumnOrder> {
        let f = File::open(path).unwrap();
        let md = ParquetMetaDataReader::new().parse_and_finish(&f).unwrap();
        md.file_metadata().column_orders().unwrap().clone()
    }

    #[test]
    fn nan_free_float_columns_become_type_defined_and_nothing_else_changes() {
        for extra in [0, 20] {
            let path = temp(&format!("a{extra}.parquet"));
            let batch = write(&path, extra);
            let before = std::fs::read(&path).unwrap();
            let o = orders(&path);
            assert_eq!(
                o[0],
                ColumnOrder::IEEE_754_TOTAL_ORDER,
                "the writer's order"
            );
            let f = File::options().read(true).write(true).open(&path).unwrap();
            let n = declare_type_defined_order(&f).unwrap();
            // t, v and the extra columns; not id (already type-defined), not bad (NaN).
            assert_eq!(n, 2 + extra);
            let after = std::fs::read(&path).unwrap();
            assert_eq!(after.len(), before.len());
            let changed = before.iter().zip(&after).filter(|(a, b)| a != b).count();
            assert_eq!(changed, n, "one byte per column");
            let o = orders(&path);
            assert_eq!(o[0], ColumnOrder::TYPE_DEFINED_ORDER(SortOrder::SIGNED));
            assert_eq!(o[1], ColumnOrder::TYPE_DEFINED_ORDER(SortOrder::SIGNED));
            assert_eq!(o[2], ColumnOrder::TYPE_DEFINED_ORDER(SortOrder::SIGNED));
            assert_eq!(o[3], ColumnOrder::IEEE_754_TOTAL_ORDER);
            assert!(o[4..]
                .iter()
                .all(|c| *c == ColumnOrder::TYPE_DEFINED_ORDER(SortOrder::SIGNED)));
            // Values read back bit for bit, and the statistics as written.
            let r = ParquetRecordBatchReaderBuilder::try_new(File::open(&path).unwrap())
                .unwrap()
                .build()
                .unwrap();
            let back: Vec<RecordBatch> = r.map(|b| b.unwrap()).collect();
            let back = arrow::compute::concat_batches(&batch.schema(), &back).unwrap();
            for c in [0, 1, 2] {
                assert_eq!(back.column(c), batch.column(c));
            }
            let bits = |b: &RecordBatch| -> Vec<u64> {
                let a = b.column(3).as_any().downcast_ref::<Float64Array>().unwrap();
                a.values().iter().map(|v| v.to_bits()).collect()
            };
            assert_eq!(bits(&back), bits(&batch));
            let md = ParquetMetaDataReader::new()
                .parse_and_finish(&File::open(&path).unwrap())
                .unwrap();
            match md.row_group(1).column(0).statistics() {
                Some(Statistics::Double(s)) => {
                    assert_eq!((s.min_opt(), s.max_opt()), (Some(&2.0), Some(&3.5)))
                }
                other => panic!("t statistics {other:?}"),
            }
            // A second pass has nothing left to change.
            assert_eq!(declare_type_defined_order(&f).unwrap(), 0);
            std::fs::remove_file(&path).ok();
        }
    }

    #[test]
    fn a_footer_not_as_expected_is_refused_and_left_unchanged() {
        let o = [
            ColumnOrder::IEEE_754_TOTAL_ORDER,
            ColumnOrder::TYPE_DEFINED_ORDER(SortOrder::SIGNED),
        ];
        let expected = order_list_tail(&o).unwrap();
        assert_eq!(expected, [0x2C, 0x2C, 0, 0, 0x1C, 0, 0]);
        let good: Vec<u8> = [&[0x19][..], &expected].concat();
        let mut t = good.clone();
        patch_tail(&mut t, &expected, 2, &[0]).unwrap();
        assert_eq!(t, [0x19, 0x2C, 0x1C, 0, 0, 0x1C, 0, 0]);
        // A field header that is not a list, an element that differs, a short list header.
        for (at, byte) in [(0, 0x18), (0, 0x09), (4, 0x01), (1, 0x1C)] {
            let mut bad = good.clone();
            bad[at] = byte;
            let before = bad.clone();
            assert!(
                patch_tail(&mut bad, &expected, 2, &[0]).is_err(),
                "{at} {byte:#x}"
            );
            assert_eq!(bad, before);
        }
        // 20 columns: the long list header with its varint count.
        let long = order_list_tail(&[ColumnOrder::IEEE_754_TOTAL_ORDER; 20]).unwrap();
        assert_eq!(long[..2], [0xFC, 20]);
        assert_eq!(long.len(), 2 + 60);

        // A file whose footer does not end as parquet 60 ends it: refused, unchanged.
        let path = temp("b.parquet");
        write(&path, 0);
        let mut bytes = std::fs::read(&path).unwrap();
        let stop = bytes.len() - 9;
        assert_eq!(bytes[stop], 0);
        bytes[stop] = 0x15;
        std::fs::write(&path, &bytes).unwrap();
        let f = File::options().read(true).write(true).open(&path).unwrap();
        assert!(declare_type_defined_order(&f).is_err());
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
        std::fs::remove_file(&path).ok();
    }
}
