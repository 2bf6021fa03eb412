use super::*;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::rc::Rc;

const IO: &str = "lifelong/reactor2/io";
const WEIGHTS: &str = "lifelong/reactor2/weights";

fn io_payload(seq: u64) -> Vec<u8> {
    format!(r#"{{"seq":{seq},"t":{},"u":[1,2,3,4,5,6],"y":[1,2,3,4]}}"#, seq as f64 / 10.0).into_bytes()
}

#[test]
fn a_recording_reads_back_with_channels_counts_and_span() {
    let mut w = RecordingWriter::new(Cursor::new(Vec::new()), &BTreeMap::new()).unwrap();
    for seq in 0..100u64 {
        w.write(IO, 1_000 + seq, 1_000 + seq, &io_payload(seq)).unwrap();
        if seq % 10 == 9 {
            w.write(WEIGHTS, 1_000 + seq, 1_000 + seq, b"{}").unwrap();
        }
    }
    w.write("elsewhere/raw", 5_000, 5_000, b"\x00\x01").unwrap();
    assert_eq!(w.messages(), 111);
    let bytes = w.finish().unwrap().into_inner();
    let rec = Recording::from_reader(Cursor::new(&bytes)).unwrap();
    let s = rec.summary();
    assert!(s.finished);
    assert_eq!(s.damage, None);
    assert_eq!(s.messages, 111);
    assert_eq!(s.span, Some((1_000, 5_000)));
    let io = s.channels.iter().find(|c| c.topic == IO).unwrap();
    assert_eq!(io.messages, 100);
    assert_eq!(io.schema, Some(("lifelong.IoSample".into(), "jsonschema".into())));
    assert_eq!(io.message_encoding, "json");
    let raw = s.channels.iter().find(|c| c.topic == "elsewhere/raw").unwrap();
    assert_eq!((raw.schema.clone(), raw.message_encoding.as_str()), (None, "application/octet-stream"));
    let io_msgs: Vec<_> = rec.on_topic(IO).collect();
    assert_eq!(io_msgs[42].data, io_payload(42));
    assert_eq!(io_msgs[42].sequence, 42);
    assert_eq!(s.metadata[METADATA_NAME]["recording_format_version"], "1");
    // The schema stored is the one in schemas/.
    let on_disk = include_str!("../../schemas/io.schema.json");
    let stream = mcap::MessageStream::new(&bytes).unwrap();
    let first = stream.into_iter().next().unwrap().unwrap();
    assert_eq!(first.channel.schema.as_ref().unwrap().data.as_ref(), on_disk.as_bytes());
}

/// A `Write + Seek` whose bytes stay readable after its writer is lost, as a file's are after
/// a crash.
#[derive(Clone, Default)]
struct Shared(Rc<RefCell<Cursor<Vec<u8>>>>);

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Shared {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().seek(pos)
    }
}

#[test]
fn a_killed_recording_keeps_everything_up_to_the_last_flush() {
    let out = Shared::default();
    let mut w = RecordingWriter::new(out.clone(), &BTreeMap::new()).unwrap();
    for seq in 0..50 {
        w.write(IO, seq, seq, &io_payload(seq)).unwrap();
    }
    w.flush().unwrap();
    for seq in 50..60 {
        w.write(IO, seq, seq, &io_payload(seq)).unwrap();
    }
    // The process dies: no finish, the last chunk never written.
    std::mem::forget(w);
    let bytes = out.0.borrow().get_ref().clone();
    let rec = Recording::from_bytes(&bytes).unwrap();
    let s = rec.summary();
    assert!(!s.finished);
    assert_eq!(s.messages, 50);
    assert!(rec.messages().iter().enumerate().all(|(i, m)| m.data == io_payload(i as u64)));
    assert!(Recording::from_bytes(b"not an mcap file").is_err());
}

#[test]
fn split_policy_and_names() {
    let p = SplitPolicy { max_bytes: Some(100), max_duration_ns: Some(1_000) };
    assert!(p.splits());
    assert!(!p.should_split(1_000_000, None, 5));
    assert!(p.should_split(100, Some(0), 5));
    assert!(p.should_split(10, Some(0), 1_000));
    assert!(!p.should_split(10, Some(0), 999));
    assert!(!SplitPolicy::default().should_split(u64::MAX, Some(0), u64::MAX));
    let base = std::path::Path::new("out/run.mcap");
    assert_eq!(split_path(base, 0, false), base);
    assert_eq!(split_path(base, 3, true), std::path::Path::new("out/run_3.mcap"));
}

#[test]
fn counting_writer_counts_the_file_size() {
    let mut c = CountingWriter::new(Cursor::new(Vec::new()));
    let size = c.size();
    c.write_all(b"hello world").unwrap();
    c.seek(SeekFrom::Start(2)).unwrap();
    c.write_all(b"xx").unwrap();
    assert_eq!(size.load(std::sync::atomic::Ordering::Relaxed), 11);
    assert_eq!(c.into_inner().into_inner(), b"hexxo world");
}

/// A zstd frame holding `content` in one raw (stored) block, as any zstd decoder reads it.
fn zstd_stored(content: &[u8]) -> Vec<u8> {
    let mut frame = vec![0x28, 0xb5, 0x2f, 0xfd, 0x20, content.len() as u8];
    let block = 1 | (content.len() as u32) << 3; // last block, raw, its size
    frame.extend_from_slice(&block.to_le_bytes()[..3]);
    frame.extend_from_slice(content);
    frame
}

#[test]
fn a_record_claiming_a_huge_length_in_a_chunk_is_damage_not_an_abort() {
    // Found by lifelong-fuzz: a message record inside a zstd chunk claiming 2^45 bytes made the
    // MCAP reader allocate them before decompressing, and the process aborted.
    let mut inner = vec![0x05];
    inner.extend_from_slice(&(1u64 << 45).to_le_bytes());
    inner.extend_from_slice(&[0; 22]);
    let records = zstd_stored(&inner);
    let mut body = Vec::new();
    body.extend_from_slice(&[0; 16]); // first and last message times
    body.extend_from_slice(&(inner.len() as u64).to_le_bytes());
    body.extend_from_slice(&0u32.to_le_bytes()); // no CRC
    body.extend_from_slice(&4u32.to_le_bytes());
    body.extend_from_slice(b"zstd");
    body.extend_from_slice(&(records.len() as u64).to_le_bytes());
    body.extend_from_slice(&records);
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.push(0x01); // header: empty profile and library
    bytes.extend_from_slice(&8u64.to_le_bytes());
    bytes.extend_from_slice(&[0; 8]);
    bytes.push(0x06);
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&body);
    let rec = Recording::from_bytes(&bytes).unwrap();
    let s = rec.summary();
    assert!(!s.finished);
    // The record was decompressed and its length read: the limit, not zstd, refused it.
    let damage = s.damage.unwrap_or_default();
    assert!(damage.contains("length exceeds limit: `35184372088832`"), "{damage}");
    assert_eq!(s.messages, 0);
}
