//! Regression tests of issue 12 for recordings built to hurt the reader,
//! each file made here byte by byte (MCAP records written by hand from the
//! specification, zstd frames by the zstd library, CRC-32 by a table
//! written here), so that nothing of the reader under test makes its input:
//!
//! * a zstd chunk that expands far past the per-file limit of decompressed
//!   bytes, and a file of many such chunks ("a small compressed MCAP
//!   expands into gigabytes"): refused with an error naming the file, the
//!   limit (`MAX_EXPANSION_RATIO`) and how far it got, the decompressed
//!   bytes never past the limit, and the live heap of the reading thread
//!   (a counting allocator, `tests/peak`) bounded by one chunk;
//! * messages on channel ids no channel record declares: counted, never
//!   kept (the live heap stays at a fraction of what they take on disk);
//! * `info` on a directory names it as a directory;
//! * a recorded `std_msgs/Float64` command whose payload is not exactly the
//!   4-byte encapsulation header and one float64 (12 bytes; see the module
//!   docs of `boomsim::run::schedule` for the CDR alignment and padding
//!   rules) is refused by topic, log time and length.

mod common;
mod peak;

use std::path::Path;

use boomsim::record::{
    decompressed_bytes_allowed, topic_names, Keep, ReadError, Recording, RecordingStream,
    MAX_EXPANSION_RATIO,
};
use boomsim::run::{CommandSchedule, Offset, ScheduleError};
use boomsim::wire::{BoomState, Float64, RosMessage};

#[global_allocator]
static GLOBAL: peak::PeakAllocator = peak::PeakAllocator;

const MAGIC: &[u8] = b"\x89MCAP0\r\n";
static ZEROS: [u8; 256 << 10] = [0; 256 << 10];

/// CRC-32 (IEEE 802.3, reflected, as MCAP uses), bit by bit per table.
fn crc32(data: &[u8]) -> u32 {
    let table: Vec<u32> = (0..256u32)
        .map(|n| {
            (0..8).fold(n, |c, _| {
                if c & 1 == 1 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                }
            })
        })
        .collect();
    !data.iter().fold(!0u32, |c, &b| {
        table[((c ^ u32::from(b)) & 0xff) as usize] ^ (c >> 8)
    })
}

fn string(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

fn record(out: &mut Vec<u8>, opcode: u8, body: &[u8]) {
    out.push(opcode);
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(body);
}

fn header(out: &mut Vec<u8>) {
    let mut b = Vec::new();
    string(&mut b, "ros2");
    string(&mut b, "hand-made by tests/hostile_recordings.rs");
    record(out, 0x01, &b);
}

/// A schema and a channel carrying `T` on `topic`.
fn schema_and_channel<T: RosMessage>(out: &mut Vec<u8>, id: u16, topic: &str) {
    let mut b = Vec::new();
    b.extend_from_slice(&id.to_le_bytes());
    string(&mut b, &T::type_name());
    string(&mut b, "ros2msg");
    string(&mut b, &T::ros2msg_schema().unwrap());
    record(out, 0x03, &b);
    let mut b = Vec::new();
    b.extend_from_slice(&id.to_le_bytes());
    b.extend_from_slice(&id.to_le_bytes());
    string(&mut b, topic);
    string(&mut b, "cdr");
    b.extend_from_slice(&0u32.to_le_bytes()); // no metadata
    record(out, 0x04, &b);
}

fn message(out: &mut Vec<u8>, channel: u16, sequence: u32, log_time: u64, data: &[u8]) {
    let mut b = Vec::new();
    b.extend_from_slice(&channel.to_le_bytes());
    b.extend_from_slice(&sequence.to_le_bytes());
    b.extend_from_slice(&log_time.to_le_bytes());
    b.extend_from_slice(&log_time.to_le_bytes());
    b.extend_from_slice(data);
    record(out, 0x05, &b);
}

/// Data end and footer (no summary), then the end magic.
fn end(out: &mut Vec<u8>) {
    record(out, 0x0F, &0u32.to_le_bytes());
    record(out, 0x02, &[0u8; 20]);
    out.extend_from_slice(MAGIC);
}

/// A zstd chunk of `records`, with its CRC.
fn chunk(out: &mut Vec<u8>, records: &[u8]) {
    let compressed = zstd::bulk::compress(records, 3).unwrap();
    let mut b = Vec::new();
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(&(records.len() as u64).to_le_bytes());
    b.extend_from_slice(&crc32(records).to_le_bytes());
    string(&mut b, "zstd");
    b.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
    b.extend_from_slice(&compressed);
    record(out, 0x06, &b);
}

/// `bytes` of message records on `channel`, 256 KiB of zeros each.
fn message_records(channel: u16, bytes: usize) -> Vec<u8> {
    let mut records = Vec::with_capacity(bytes + 8192);
    let mut sequence = 0;
    while records.len() < bytes {
        message(&mut records, channel, sequence, u64::from(sequence), &ZEROS);
        sequence += 1;
    }
    records
}

fn write(name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let path = common::tmp_in("hostile_recordings", name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// Reads every message of `/boom/state` as `info` does and returns how the
/// read ended, the messages handed out and the peak live heap of the read.
fn read_states(path: &Path) -> (Result<Recording, ReadError>, u64, u64) {
    let ((result, handed_out), peak) = peak::peak_during(|| {
        let mut stream = match RecordingStream::open(path, Keep::Topics(&[topic_names::STATE])) {
            Ok(s) => s,
            Err(e) => return (Err(e), 0),
        };
        let mut n = 0;
        loop {
            match stream.next_message() {
                Ok(Some(_)) => n += 1,
                Ok(None) => return (stream.finish(), n),
                Err(e) => return (Err(e), n),
            }
        }
    });
    (result, handed_out, peak)
}

fn assert_bomb_refused(path: &Path, e: ReadError, file_len: u64) {
    let text = e.to_string();
    let ReadError::DecompressionBomb {
        file_bytes,
        decompressed,
        allowed,
        ..
    } = e
    else {
        panic!("not refused as a bomb: {text}");
    };
    assert!(file_bytes <= file_len);
    assert_eq!(allowed, decompressed_bytes_allowed(file_bytes));
    assert!(
        decompressed <= allowed + 1,
        "decompression stops at the limit"
    );
    let name = path.display().to_string();
    for part in [
        name.as_str(),
        "MAX_EXPANSION_RATIO",
        &MAX_EXPANSION_RATIO.to_string(),
        &allowed.to_string(),
    ] {
        assert!(text.contains(part), "`{part}` not in: {text}");
    }
}

/// A single zstd chunk of 200 MiB of messages (under MAX_RECORD_BYTES,
/// with a valid CRC) in a file of a few kilobytes: the old reader
/// decompressed and kept all of it; now decompression stops at the file's
/// limit, 64 MiB plus MAX_EXPANSION_RATIO times the file size.
#[test]
fn a_zstd_chunk_that_expands_far_past_the_limit_is_refused_by_name() {
    let declared = 200 << 20;
    let mut file = MAGIC.to_vec();
    header(&mut file);
    schema_and_channel::<BoomState>(&mut file, 1, topic_names::STATE);
    chunk(&mut file, &message_records(1, declared));
    end(&mut file);
    assert!(file.len() < 64 << 10, "{} bytes", file.len());
    assert!(declared as u64 > decompressed_bytes_allowed(file.len() as u64));
    let path = write("one-chunk-bomb.mcap", &file);
    let (result, _, peak) = read_states(&path);
    assert_bomb_refused(&path, result.unwrap_err(), file.len() as u64);
    // The reader reserves one chunk's declared size at most.
    assert!(peak < declared as u64 + (1 << 20), "peak {peak} bytes");

    let out = common::boomsim(&["info", path.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = common::stderr(&out);
    assert!(
        err.contains("MAX_EXPANSION_RATIO") && err.contains("one-chunk-bomb.mcap"),
        "{err}"
    );
}

/// "each record is capped at 1 GiB but the total is not": a thousand
/// chunks of 4 MiB each (4 GiB in all, in a few hundred kB of file) are refused
/// once their total passes the file's limit, and while they are read the
/// live heap stays at about one chunk, although every message is on the
/// topic `info` keeps.
#[test]
fn many_compressed_chunks_are_bounded_per_file() {
    let per_chunk = 4 << 20;
    let records = message_records(1, per_chunk);
    let mut one = Vec::new();
    chunk(&mut one, &records);
    drop(records);
    let mut file = MAGIC.to_vec();
    header(&mut file);
    schema_and_channel::<BoomState>(&mut file, 1, topic_names::STATE);
    for _ in 0..1000 {
        file.extend_from_slice(&one);
    }
    end(&mut file);
    let total = 1000 * per_chunk as u64;
    eprintln!(
        "{} chunks of {per_chunk} bytes in {} bytes of file; limit {}",
        1000,
        file.len(),
        decompressed_bytes_allowed(file.len() as u64)
    );
    assert!(total > 3 * decompressed_bytes_allowed(file.len() as u64));
    let path = write("many-chunk-bomb.mcap", &file);
    let (result, handed_out, peak) = read_states(&path);
    assert!(handed_out > 100, "messages before the limit are read");
    assert_bomb_refused(&path, result.unwrap_err(), file.len() as u64);
    assert!(
        peak < 2 * per_chunk as u64 + (1 << 20),
        "peak {peak} bytes, more than about one chunk of {per_chunk}"
    );
}

/// "messages on undeclared channels are kept": 20,000 messages of 1 KiB on
/// channel ids that no channel record declares are counted and never
/// kept, whatever the reader is asked to keep.
#[test]
fn messages_on_undeclared_channels_are_counted_never_kept() {
    let mut file = MAGIC.to_vec();
    header(&mut file);
    schema_and_channel::<BoomState>(&mut file, 1, topic_names::STATE);
    let n = 20_000u32;
    for i in 0..n {
        message(&mut file, 3 + (i % 7) as u16, i, u64::from(i), &[7u8; 1024]);
    }
    end(&mut file);
    let path = write("undeclared.mcap", &file);
    let (rec, peak) = peak::peak_during(|| Recording::open(&path).unwrap());
    assert!(rec.messages.is_empty());
    assert_eq!(rec.undeclared_messages, u64::from(n));
    assert_eq!(rec.message_count(), u64::from(n));
    assert!(rec.damage.is_none(), "{:?}", rec.damage);
    assert!(
        peak < file.len() as u64 / 10,
        "peak {peak} bytes for a {} byte file",
        file.len()
    );
    let out = common::boomsim(&["info", path.to_str().unwrap()]);
    let text = common::stdout(&out);
    assert!(
        text.contains("undeclared: 20000 messages"),
        "{text}{}",
        common::stderr(&out)
    );
}

/// "`info` on a directory says 'the file is empty'".
#[test]
fn info_on_a_directory_says_it_is_a_directory() {
    let dir = common::root().join("tests/data");
    assert!(matches!(
        Recording::open(&dir),
        Err(ReadError::IsDirectory { .. })
    ));
    let out = common::boomsim(&["info", "tests/data"]);
    assert!(!out.status.success());
    let err = common::stderr(&out);
    assert!(
        err.contains("`tests/data` is a directory") && !err.contains("empty"),
        "{err}"
    );
}

/// A command log with one `/boom/deploy_speed` message of payload
/// `payload` at log time 2 s.
fn command_log(name: &str, payload: &[u8]) -> std::path::PathBuf {
    let mut file = MAGIC.to_vec();
    header(&mut file);
    schema_and_channel::<Float64>(&mut file, 1, topic_names::DEPLOY_SPEED);
    message(&mut file, 1, 1, 2_000_000_000, payload);
    end(&mut file);
    write(name, &file)
}

/// "the same for the MCAP command path (trailing bytes after the value are
/// accepted today)": a Float64 payload is exactly 12 bytes (4-byte
/// encapsulation header, then the float64 at body offset 0, which its
/// 8-byte alignment leaves unpadded, and no end padding: 12 is a multiple
/// of 4). Anything else is refused by topic, log time and length.
#[test]
fn recorded_float64_commands_must_be_exactly_header_and_one_double() {
    let mut exact = vec![0x00, 0x01, 0x00, 0x00];
    exact.extend_from_slice(&0.05f64.to_le_bytes());
    let mut big_endian = vec![0x00, 0x00, 0x00, 0x00];
    big_endian.extend_from_slice(&0.05f64.to_be_bytes());
    for (name, payload) in [("exact.mcap", &exact), ("big-endian.mcap", &big_endian)] {
        let rec = Recording::open(&command_log(name, payload)).unwrap();
        let s =
            CommandSchedule::from_recording(&rec, topic_names::DEPLOY_SPEED, Offset::FirstToZero)
                .unwrap();
        assert_eq!(s.commands()[0].command.value(), 0.05, "{name}");
    }
    let mut trailing = exact.clone();
    trailing.push(0);
    let mut padded = exact.clone();
    padded[3] = 0x01; // options: one padding byte, which 12 bytes cannot hold
                      // A sequence<float64> of two and a 1000-character string under the type name.
    let mut sequence = vec![0x00, 0x01, 0x00, 0x00, 2, 0, 0, 0, 0, 0, 0, 0];
    sequence.extend_from_slice(&[0u8; 16]);
    let mut text = vec![0x00, 0x01, 0x00, 0x00];
    text.extend_from_slice(&1001u32.to_le_bytes());
    text.extend(std::iter::repeat_n(b'a', 1000));
    text.push(0);
    let cases: [(&str, &[u8]); 5] = [
        ("trailing.mcap", &trailing),
        ("padded.mcap", &padded),
        ("sequence.mcap", &sequence),
        ("string.mcap", &text),
        ("one-byte.mcap", &[0x00]),
    ];
    for (name, payload) in cases {
        let path = command_log(name, payload);
        let rec = Recording::open(&path).unwrap();
        let e =
            CommandSchedule::from_recording(&rec, topic_names::DEPLOY_SPEED, Offset::FirstToZero)
                .unwrap_err();
        let ScheduleError::CommandPayload {
            index,
            log_time,
            len,
            ..
        } = &e
        else {
            panic!("{name}: not refused for its payload: {e}");
        };
        assert_eq!((*index, *log_time, *len), (0, 2_000_000_000, payload.len()));
    }
    // By the command line, with what is accepted.
    let path = command_log("trailing-cli.mcap", &trailing);
    let out = common::boomsim(&[
        "replay",
        path.to_str().unwrap(),
        "--config",
        "config/default.toml",
    ]);
    assert!(!out.status.success());
    let err = common::stderr(&out);
    for part in [
        "topic `/boom/deploy_speed`",
        "log time 2000000000 ns",
        "13 bytes",
        "exactly 12 bytes",
    ] {
        assert!(err.contains(part), "`{part}` not in: {err}");
    }
}
