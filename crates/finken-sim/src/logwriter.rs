//! The thread that writes a log: the simulation encodes each message and hands over
//! batches of them; this thread puts them into the MCAP file, which compresses its chunks
//! with zstd. zstd was a fifth of a logged run's time, and on its own thread it overlaps
//! with the next steps (the machine has a core to spare unless `--threads` takes it).
//!
//! The channel between the two holds a few batches only, so a writer slower than the
//! simulation slows the simulation down instead of filling the memory. If writing fails,
//! the thread stops and the next hand-over reports the error; if the simulation stops
//! without finishing (an error elsewhere, a panic), the thread still finishes the file, so
//! what was written stays readable.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

/// The MCAP writer of a log file.
pub type McapWriter = mcap::Writer<BufWriter<File>>;

/// Bytes of messages per batch before it is handed over.
const BATCH_BYTES: usize = 1 << 20;
/// Batches that may wait for the writing thread.
const QUEUE: usize = 4;

/// Messages encoded but not yet handed over.
#[derive(Debug, Default)]
struct Batch {
    headers: Vec<mcap::records::MessageHeader>,
    /// Where each message's bytes end in `bytes`.
    ends: Vec<usize>,
    bytes: Vec<u8>,
}

enum Job {
    Messages(Batch),
    /// Write this metadata record (name, entries) and finish the file.
    Finish(Option<(String, BTreeMap<String, String>)>),
}

/// The writing thread and the batch being filled.
pub struct Background {
    batch: Batch,
    queue: Option<SyncSender<Job>>,
    thread: Option<JoinHandle<Result<(), String>>>,
}

impl std::fmt::Debug for Background {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Background({} messages waiting)",
            self.batch.headers.len()
        )
    }
}

impl Background {
    /// Starts the thread that writes to `writer`. Errors are messages (the caller names
    /// the file).
    pub fn start(writer: McapWriter) -> Result<Background, String> {
        let (queue, jobs) = sync_channel(QUEUE);
        let thread = std::thread::Builder::new()
            .name("finken-log".into())
            .spawn(move || write_all(writer, jobs))
            .map_err(|e| format!("cannot start the log's thread: {e}"))?;
        Ok(Background {
            batch: Batch::default(),
            queue: Some(queue),
            thread: Some(thread),
        })
    }

    /// Adds a message: `encode` appends its bytes to the buffer it is given.
    pub fn message<E>(
        &mut self,
        header: mcap::records::MessageHeader,
        encode: impl FnOnce(&mut Vec<u8>) -> Result<(), E>,
    ) -> Result<(), String>
    where
        E: std::fmt::Display,
    {
        let start = self.batch.bytes.len();
        if let Err(e) = encode(&mut self.batch.bytes) {
            self.batch.bytes.truncate(start);
            return Err(e.to_string());
        }
        self.batch.headers.push(header);
        self.batch.ends.push(self.batch.bytes.len());
        if self.batch.bytes.len() >= BATCH_BYTES {
            self.hand_over()?;
        }
        Ok(())
    }

    /// Hands the batch to the thread.
    fn hand_over(&mut self) -> Result<(), String> {
        let batch = std::mem::take(&mut self.batch);
        let sent = match &self.queue {
            Some(q) => q.send(Job::Messages(batch)).is_ok(),
            None => false,
        };
        if sent { Ok(()) } else { Err(self.stop()) }
    }

    /// The thread has gone: its error.
    fn stop(&mut self) -> String {
        self.queue = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            Some(Err(_)) => "the log's thread panicked".into(),
            _ => "the log's thread has stopped".into(),
        }
    }

    /// Writes what is left and the metadata record `meta` (name, entries), finishes the
    /// file and waits for the thread.
    pub fn finish(
        mut self,
        meta: Option<(String, BTreeMap<String, String>)>,
    ) -> Result<(), String> {
        self.hand_over()?;
        let sent = match self.queue.take() {
            Some(q) => q.send(Job::Finish(meta)).is_ok(),
            None => false,
        };
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) if sent => r,
            Some(Ok(Err(e))) => Err(e),
            Some(Err(_)) => Err("the log's thread panicked".into()),
            _ => Err("the log's thread has stopped".into()),
        }
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        // not finished: hand over what there is; the thread finishes the file when the
        // queue closes
        if let Some(q) = self.queue.take() {
            let _ = q.send(Job::Messages(std::mem::take(&mut self.batch)));
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The thread's loop: every batch into the file, then the end.
fn write_all(mut writer: McapWriter, jobs: Receiver<Job>) -> Result<(), String> {
    let mut meta = None;
    while let Ok(job) = jobs.recv() {
        match job {
            Job::Messages(b) => {
                let mut start = 0;
                for (header, &end) in b.headers.iter().zip(&b.ends) {
                    writer
                        .write_to_known_channel(header, &b.bytes[start..end])
                        .map_err(|e| e.to_string())?;
                    start = end;
                }
            }
            Job::Finish(m) => {
                meta = m;
                break;
            }
        }
    }
    // finished, or the simulation side went away: either way the file gets its summary
    // and index
    if let Some((name, metadata)) = meta {
        writer
            .write_metadata(&mcap::records::Metadata { name, metadata })
            .map_err(|e| e.to_string())?;
    }
    writer.finish().map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory for one test's file, and the file's path in it.
    fn scratch(name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
        let dir =
            std::env::temp_dir().join(format!("finken-logwriter-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{name}.mcap"));
        (dir, path)
    }

    fn writer(path: &std::path::Path) -> (McapWriter, u16) {
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .create(BufWriter::new(File::create(path).unwrap()))
            .unwrap();
        let sid = w.add_schema("s", "jsonschema", b"{}").unwrap();
        let ch = w.add_channel(sid, "/t", "json", &BTreeMap::new()).unwrap();
        (w, ch)
    }

    fn header(channel: u16, k: u32) -> mcap::records::MessageHeader {
        mcap::records::MessageHeader {
            channel_id: channel,
            sequence: k,
            log_time: k as u64,
            publish_time: k as u64,
        }
    }

    fn messages(path: &std::path::Path) -> Vec<(u64, Vec<u8>)> {
        let bytes = std::fs::read(path).unwrap();
        mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (m.log_time, m.data.to_vec())
            })
            .collect()
    }

    #[test]
    fn every_message_arrives_in_order_and_the_metadata_at_the_end() {
        let (dir, path) = scratch("order");
        let (w, ch) = writer(&path);
        let mut bg = Background::start(w).unwrap();
        // enough to fill several batches
        for k in 0..30_000u32 {
            bg.message(header(ch, k), |b: &mut Vec<u8>| {
                serde_json::to_writer(b, &serde_json::json!({ "k": k, "pad": "x".repeat(40) }))
            })
            .unwrap();
        }
        let mut meta = BTreeMap::new();
        meta.insert("json".to_string(), "{}".to_string());
        bg.finish(Some(("summary".into(), meta))).unwrap();
        let got = messages(&path);
        assert_eq!(got.len(), 30_000);
        for (k, (t, data)) in got.iter().enumerate() {
            assert_eq!(*t, k as u64);
            let v: serde_json::Value = serde_json::from_slice(data).unwrap();
            assert_eq!(v["k"], k as u64);
        }
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.metadata_indexes.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_log_dropped_unfinished_is_still_readable() {
        let (dir, path) = scratch("dropped");
        let (w, ch) = writer(&path);
        let mut bg = Background::start(w).unwrap();
        for k in 0..100u32 {
            bg.message(header(ch, k), |b: &mut Vec<u8>| {
                serde_json::to_writer(b, &serde_json::json!({ "k": k }))
            })
            .unwrap();
        }
        // a failed encoding leaves nothing behind
        let bad = bg.message(header(ch, 100), |b: &mut Vec<u8>| {
            b.extend_from_slice(b"{\"half");
            Err::<(), _>("no")
        });
        assert_eq!(bad, Err("no".to_string()));
        drop(bg);
        let got = messages(&path);
        assert_eq!(got.len(), 100);
        assert!(
            mcap::Summary::read(&std::fs::read(&path).unwrap())
                .unwrap()
                .is_some()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
