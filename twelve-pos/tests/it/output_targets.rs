//! What `io::write_atomically` does to paths that are not plain files: a device or FIFO is
//! written in place (renaming over it would replace it, which as root turns `/dev/null`
//! into a regular file), and a symbolic link stays a link to the file it names.

use std::{os::unix::fs::FileTypeExt, path::PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("output-targets-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_fifo_is_written_in_place_and_stays_a_fifo() {
    let dir = scratch("fifo");
    let fifo = dir.join("pipe");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !matches!(made, Ok(s) if s.success()) {
        eprintln!("mkfifo is not available here; skipped");
        return;
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    twelve_pos::io::write_file(&fifo, "calibration\n").unwrap();
    // Checked before the reader is joined: had the FIFO been replaced, the reader would
    // wait for a writer forever, and the failed assertion ends the test instead.
    let kind = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(kind.is_fifo(), "the FIFO was replaced by {kind:?}");
    assert_eq!(reader.join().unwrap(), "calibration\n");
    // Nothing else was left in the directory (no temporary beside the FIFO).
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn dev_null_takes_output_and_stays_a_device() {
    let null = std::path::Path::new("/dev/null");
    let before = std::fs::metadata(null).unwrap().file_type();
    if !before.is_char_device() {
        eprintln!("/dev/null is not a character device on this machine; skipped");
        return;
    }
    // Only safe to run because the FIFO test above proves the in-place path; the check
    // afterwards is what a regression would trip.
    twelve_pos::io::write_file(null, "discarded").unwrap();
    assert!(
        std::fs::metadata(null)
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn a_symbolic_link_stays_a_link_and_its_target_is_replaced() {
    let dir = scratch("link");
    let real = dir.join("real.json");
    let link = dir.join("link.json");
    std::fs::write(&real, "old").unwrap();
    std::os::unix::fs::symlink(&real, &link).unwrap();
    twelve_pos::io::write_file(&link, "new").unwrap();
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}
