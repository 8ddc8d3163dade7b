//! An append-only journal of records (the edits a copy received or made, say): each record is
//! flushed to disk before [`Journal::append`] returns, so a process killed at any moment loses
//! no record it had appended, and a record the kill left half written is dropped when the
//! journal is next opened.
//!
//! Layout: the signature `GSKJRNL1`, then records, each a little-endian `u32` length, the
//! CRC-32 of the payload (`u32`, little-endian) and the payload. A record that runs past the
//! end of the file, or the last record when its checksum fails, is a torn tail: opening cuts
//! it off. A checksum that fails before the last record is damage, not a torn write, and
//! opening refuses the journal rather than drop what follows.

use std::fs;
use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};

use crate::error::Error;

/// The first bytes of a journal.
pub const SIGNATURE: [u8; 8] = *b"GSKJRNL1";

/// The largest record a journal holds.
pub const MAX_RECORD: usize = 64 << 20;

/// An open journal, appending at its end.
#[derive(Debug)]
pub struct Journal {
    file: fs::File,
    path: PathBuf,
}

fn in_journal(path: &Path, problem: impl Into<String>) -> Error {
    Error::InFile {
        path: path.to_path_buf(),
        error: Box::new(Error::Damaged(problem.into())),
    }
}

impl Journal {
    /// Opens the journal at `path` (making it if there is none) and returns it with its
    /// records, oldest first. A torn tail is cut off; damage before it is an error that names
    /// the file and where.
    pub fn open(path: &Path) -> Result<(Journal, Vec<Vec<u8>>), Error> {
        let io = |e: std::io::Error| Error::InFile {
            path: path.to_path_buf(),
            error: Box::new(e.into()),
        };
        let mut file = fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(io)?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io)?;
        let (records, good) = if bytes.len() < SIGNATURE.len() && SIGNATURE.starts_with(&bytes) {
            // New, or its making was cut short.
            (Vec::new(), 0)
        } else if !bytes.starts_with(&SIGNATURE) {
            return Err(in_journal(path, "this is not a geosketch journal"));
        } else {
            read_records(&bytes).map_err(|problem| in_journal(path, problem))?
        };
        if good == 0 {
            file.set_len(0).map_err(io)?;
            file.write_all(&SIGNATURE).map_err(io)?;
        } else if good < bytes.len() {
            file.set_len(good as u64).map_err(io)?;
        }
        file.sync_all().map_err(io)?;
        // Appends go to the end.
        let file = fs::OpenOptions::new().append(true).open(path).map_err(io)?;
        Ok((
            Journal {
                file,
                path: path.to_path_buf(),
            },
            records,
        ))
    }

    /// Appends a record and flushes it to disk; once this returns, the record survives a
    /// crash.
    pub fn append(&mut self, payload: &[u8]) -> Result<(), Error> {
        if payload.len() > MAX_RECORD {
            return Err(in_journal(
                &self.path,
                format!(
                    "a record of {} bytes is over the {MAX_RECORD} a journal holds",
                    payload.len()
                ),
            ));
        }
        let mut record = Vec::with_capacity(payload.len() + 8);
        record.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        record.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
        record.extend_from_slice(payload);
        let io = |e: std::io::Error| Error::InFile {
            path: self.path.clone(),
            error: Box::new(e.into()),
        };
        self.file.write_all(&record).map_err(io)?;
        self.file.sync_data().map_err(io)
    }
}

impl Journal {
    /// Drops every record (once what they hold is safe elsewhere, in a saved scene), leaving
    /// an empty journal.
    pub fn clear(&mut self) -> Result<(), Error> {
        let io = |e: std::io::Error| Error::InFile {
            path: self.path.clone(),
            error: Box::new(e.into()),
        };
        self.file.set_len(SIGNATURE.len() as u64).map_err(io)?;
        self.file.sync_all().map_err(io)
    }
}

/// The records of a journal's bytes (signature included) and the length of its good part.
fn read_records(bytes: &[u8]) -> Result<(Vec<Vec<u8>>, usize), String> {
    let mut records = Vec::new();
    let mut at = SIGNATURE.len();
    while at < bytes.len() {
        let Some(head) = bytes.get(at..at + 8) else {
            break; // A torn header.
        };
        let len = u32::from_le_bytes([head[0], head[1], head[2], head[3]]) as usize;
        let crc = u32::from_le_bytes([head[4], head[5], head[6], head[7]]);
        let end = at + 8 + len;
        if len > MAX_RECORD || end > bytes.len() {
            break; // Runs past the end: torn (a damaged length reads the same way).
        }
        let payload = &bytes[at + 8..end];
        if crc32fast::hash(payload) != crc {
            if end == bytes.len() {
                break; // The last record, torn.
            }
            return Err(format!("the record at byte {at} is damaged"));
        }
        records.push(payload.to_vec());
        at = end;
    }
    Ok((records, at))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("geosketch-journal-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        let _ = fs::remove_file(&path);
        path
    }

    fn records(n: usize) -> Vec<Vec<u8>> {
        (0..n).map(|i| vec![i as u8; 3 + i * 7]).collect()
    }

    #[test]
    fn records_come_back_in_order_after_reopening() {
        let path = temp("order.journal");
        let (mut j, none) = Journal::open(&path).unwrap();
        assert!(none.is_empty());
        for r in records(5) {
            j.append(&r).unwrap();
        }
        drop(j);
        let (mut j, back) = Journal::open(&path).unwrap();
        assert_eq!(back, records(5));
        j.append(b"more").unwrap();
        let (_, back) = Journal::open(&path).unwrap();
        assert_eq!(back.len(), 6);
        assert_eq!(back[5], b"more");
    }

    #[test]
    fn a_cleared_journal_holds_nothing_and_takes_new_records() {
        let path = temp("cleared.journal");
        let (mut j, _) = Journal::open(&path).unwrap();
        for r in records(3) {
            j.append(&r).unwrap();
        }
        j.clear().unwrap();
        j.append(b"after").unwrap();
        drop(j);
        assert_eq!(Journal::open(&path).unwrap().1, vec![b"after".to_vec()]);
    }

    #[test]
    fn a_tail_torn_anywhere_is_cut_off_and_the_rest_kept() {
        let path = temp("torn.journal");
        let (mut j, _) = Journal::open(&path).unwrap();
        for r in records(3) {
            j.append(&r).unwrap();
        }
        drop(j);
        let whole = fs::read(&path).unwrap();
        let last = whole.len() - (8 + records(3)[2].len());
        for cut in last..whole.len() {
            fs::write(&path, &whole[..cut]).unwrap();
            let (mut j, back) = Journal::open(&path).unwrap();
            assert_eq!(back, records(2), "cut at {cut}");
            assert_eq!(fs::metadata(&path).unwrap().len() as usize, last);
            j.append(b"after").unwrap();
            let (_, back) = Journal::open(&path).unwrap();
            assert_eq!(back.last().unwrap(), b"after");
        }
        // A last record written as zeros (a crash after the file grew) is torn too.
        let mut zeroed = whole.clone();
        zeroed[last + 8..].fill(0);
        fs::write(&path, &zeroed).unwrap();
        assert_eq!(Journal::open(&path).unwrap().1, records(2));
    }

    #[test]
    fn damage_before_the_tail_is_refused_and_kept() {
        let path = temp("damaged.journal");
        let (mut j, _) = Journal::open(&path).unwrap();
        for r in records(3) {
            j.append(&r).unwrap();
        }
        drop(j);
        let mut bytes = fs::read(&path).unwrap();
        bytes[SIGNATURE.len() + 9] ^= 0x10;
        fs::write(&path, &bytes).unwrap();
        let e = Journal::open(&path).unwrap_err().to_string();
        assert!(
            e.contains("damaged.journal") && e.contains("damaged"),
            "{e}"
        );
        assert_eq!(fs::read(&path).unwrap(), bytes, "nothing is cut");
        fs::write(&path, b"not a journal at all").unwrap();
        assert!(Journal::open(&path).is_err());
        // A journal whose making stopped inside its signature starts anew.
        fs::write(&path, &SIGNATURE[..3]).unwrap();
        assert!(Journal::open(&path).unwrap().1.is_empty());
    }

    /// Run as a child process by the next test: appends records and says which, until killed.
    #[test]
    #[ignore = "a child process of a_process_killed_while_appending_loses_no_record_it_had_appended"]
    fn appending_child() {
        let Some(path) = std::env::var_os("GEOSKETCH_JOURNAL_CHILD") else {
            return;
        };
        let (mut j, _) = Journal::open(Path::new(&path)).unwrap();
        let mut out = std::io::stdout();
        for i in 0u32.. {
            j.append(&i.to_le_bytes().repeat(1 + (i as usize % 50)))
                .unwrap();
            writeln!(out, "appended {i}").unwrap();
            out.flush().unwrap();
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_process_killed_while_appending_loses_no_record_it_had_appended() {
        use std::io::BufRead as _;
        let path = temp("killed.journal");
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "journal::tests::appending_child",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .env("GEOSKETCH_JOURNAL_CHILD", &path)
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
        let mut acknowledged = None;
        while let Some(Ok(line)) = lines.next() {
            if let Some(n) = line.strip_prefix("appended ") {
                acknowledged = n.parse::<u32>().ok();
                if acknowledged >= Some(200) {
                    break;
                }
            }
        }
        // SIGKILL: no destructor, no flush.
        child.kill().unwrap();
        child.wait().unwrap();
        let acknowledged = acknowledged.expect("the child appended");
        let (_, back) = Journal::open(&path).unwrap();
        assert!(
            back.len() > acknowledged as usize,
            "{} records, {acknowledged} acknowledged",
            back.len()
        );
        for (i, r) in back.iter().enumerate() {
            let i = i as u32;
            assert_eq!(*r, i.to_le_bytes().repeat(1 + (i as usize % 50)));
        }
    }
}
