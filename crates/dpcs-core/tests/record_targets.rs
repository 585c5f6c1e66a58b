//! Where the MCAP recorder may write: a non-regular target (directory, FIFO) is refused without
//! touching it, a symbolic link is written through and kept, a full disk and an unwritable
//! directory give typed errors and leave no unreadable file behind.
//!
//! The full-disk case mounts a small tmpfs, which needs root: it is `#[ignore]`d (reported as
//! ignored) and `scripts/test.sh` runs it with `--include-ignored` when it runs as root. The
//! unwritable directory is a 0555 directory for other users and a read-only tmpfs for root
//! (whom mode bits do not stop), so it runs everywhere. No test ever aims at a device node.

mod common;
use common::{listing, scratch};

use std::path::Path;
use std::process::Command;

use dpcs_core::record::{RecordError, Recorder, RecorderOptions};

/// Messages on `/x` of a finished file, read back with the mcap crate.
fn count_messages(path: &Path) -> usize {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/x")
        .count()
}

/// A recorder at `path` with `n` messages on `/x`.
fn record(path: &Path, n: usize) -> Result<Recorder, RecordError> {
    let mut rec = Recorder::create(path, "{}")?;
    let ch = rec.channel("/x", "x", "{}")?;
    for k in 0..n {
        rec.write(ch, k as f64 * 1e-3, &(k as f64))?;
    }
    Ok(rec)
}

#[test]
fn a_directory_target_is_refused_by_name_and_left_alone() {
    let dir = scratch("targets", "dir");
    let target = dir.join("out.mcap");
    std::fs::create_dir(&target).unwrap();
    let err = Recorder::create(&target, "{}").unwrap_err();
    match &err {
        RecordError::NotAFile { path, kind } => {
            assert_eq!(path, &target);
            assert_eq!(*kind, "directory");
        }
        other => panic!("expected NotAFile, got {other:?}"),
    }
    assert!(err.to_string().contains("out.mcap"), "{err}");
    assert!(target.is_dir());
    assert_eq!(listing(&dir), ["out.mcap"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_fifo_target_is_refused_without_opening_it() {
    let dir = scratch("targets", "fifo");
    let target = dir.join("pipe.mcap");
    let made = Command::new("mkfifo").arg(&target).status();
    assert!(
        made.is_ok_and(|s| s.success()),
        "mkfifo {}",
        target.display()
    );
    // Opening a FIFO for writing would block without a reader: returning at all shows the
    // recorder only inspected it.
    let err = Recorder::create(&target, "{}").unwrap_err();
    assert!(
        matches!(&err, RecordError::NotAFile { kind: "FIFO", path } if path == &target),
        "{err:?}"
    );
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&target)
        .unwrap()
        .file_type()
        .is_fifo());
    // A FIFO at the partial name is refused too (an abort would rename onto it).
    let other = dir.join("run.mcap");
    let partial = dir.join("run.partial.mcap");
    assert!(Command::new("mkfifo")
        .arg(&partial)
        .status()
        .unwrap()
        .success());
    assert!(matches!(
        Recorder::create(&other, "{}"),
        Err(RecordError::NotAFile { kind: "FIFO", .. })
    ));
    assert_eq!(listing(&dir), ["pipe.mcap", "run.partial.mcap"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_symbolic_link_is_written_through_and_kept() {
    let dir = scratch("targets", "link");
    let store = dir.join("store");
    std::fs::create_dir(&store).unwrap();
    let real = store.join("real.mcap");
    std::fs::write(&real, b"old contents").unwrap();
    let link = dir.join("run.mcap");
    // A relative link, resolved against the link's directory.
    std::os::unix::fs::symlink("store/real.mcap", &link).unwrap();

    let rec = record(&link, 7).unwrap();
    assert_eq!(rec.target_path(), store.join("real.mcap"));
    // The temporary file lives next to the target (same file system for the rename).
    assert_eq!(listing(&store).len(), 2);
    let finished = rec.finish().unwrap();
    assert_eq!(finished, link);
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(
        std::fs::read_link(&link).unwrap(),
        Path::new("store/real.mcap")
    );
    assert_eq!(count_messages(&real), 7);
    assert_eq!(count_messages(&link), 7);
    assert_eq!(listing(&store), ["real.mcap"]);
    assert_eq!(listing(&dir), ["run.mcap", "store"]);

    // A dangling link gets its target created; an aborted run is named after the target.
    let dangling = dir.join("new.mcap");
    std::os::unix::fs::symlink(store.join("fresh.mcap"), &dangling).unwrap();
    record(&dangling, 3).unwrap().finish().unwrap();
    assert_eq!(count_messages(&store.join("fresh.mcap")), 3);
    let partial = record(&dangling, 2).unwrap().abort("test").unwrap();
    assert_eq!(partial, store.join("fresh.partial.mcap"));
    assert_eq!(count_messages(&partial), 2);

    // A link to a directory is refused like the directory.
    let to_dir = dir.join("dir.mcap");
    std::os::unix::fs::symlink(&store, &to_dir).unwrap();
    assert!(matches!(
        Recorder::create(&to_dir, "{}"),
        Err(RecordError::NotAFile { kind: "directory", ref path }) if path == &to_dir
    ));
    // A link loop is an error, not a hang.
    let a = dir.join("a.mcap");
    let b = dir.join("b.mcap");
    std::os::unix::fs::symlink(&b, &a).unwrap();
    std::os::unix::fs::symlink(&a, &b).unwrap();
    assert!(matches!(
        Recorder::create(&a, "{}"),
        Err(RecordError::Io {
            action: "resolving",
            ..
        })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Mounts a tmpfs of `size` at `dir` (`ro` for read-only); `false` if this process may not.
fn mount_tmpfs(dir: &Path, options: &str) -> bool {
    Command::new("mount")
        .args(["-t", "tmpfs", "-o", options, "tmpfs"])
        .arg(dir)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn unmount(dir: &Path) {
    let ok = Command::new("umount")
        .arg(dir)
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "could not unmount {}", dir.display());
}

#[test]
#[ignore = "mounts a 64 KiB tmpfs, which needs root: scripts/test.sh runs it as root with --include-ignored"]
fn a_full_disk_gives_a_typed_error_and_leaves_no_file() {
    let dir = scratch("targets", "full");
    let mnt = dir.join("mnt");
    std::fs::create_dir(&mnt).unwrap();
    assert!(
        mount_tmpfs(&mnt, "size=64k"),
        "cannot mount a 64 KiB tmpfs on {} (this test needs root)",
        mnt.display()
    );
    let target = mnt.join("run.mcap");
    // Uncompressible-ish payloads in small chunks: the 64 KiB fill up during the writes.
    let options = RecorderOptions {
        chunk_size_bytes: 4096,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create_with_options(&target, "{}", options).unwrap();
    let ch = rec.channel("/x", "x", "{}").unwrap();
    let mut first_error = None;
    for k in 0..200_000u64 {
        let noise: Vec<u64> = (0..16)
            .map(|i| (k * 16 + i).wrapping_mul(0x9E37_79B9_7F4A_7C15))
            .collect();
        if let Err(e) = rec.write(ch, k as f64 * 1e-3, &noise) {
            first_error = Some(e);
            break;
        }
    }
    let first_error = first_error.expect("64 KiB must fill up");
    assert!(
        first_error.to_string().contains("No space left"),
        "{first_error}"
    );
    let err = rec.finish().unwrap_err();
    match &err {
        RecordError::Incomplete { path, kept, .. } => {
            assert_eq!(path, &target);
            assert_eq!(kept, &None);
        }
        other => panic!("expected Incomplete, got {other:?}"),
    }
    assert!(
        err.to_string().contains("the unfinished file was removed"),
        "{err}"
    );
    // Nothing under the final, partial or temporary name: the file system is empty again.
    assert!(listing(&mnt).is_empty(), "{:?}", listing(&mnt));
    unmount(&mnt);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unwritable_directory_gives_a_typed_error_naming_the_path() {
    let dir = scratch("targets", "ro");
    let locked = dir.join("locked");
    std::fs::create_dir(&locked).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
    // Root ignores the mode bits: use a read-only mount instead.
    let probe = locked.join("probe");
    let mounted = if std::fs::write(&probe, b"").is_ok() {
        std::fs::remove_file(&probe).unwrap();
        assert!(
            mount_tmpfs(&locked, "ro,size=16k"),
            "mode 0555 does not stop this user (root) and a read-only tmpfs cannot be mounted on {}",
            locked.display()
        );
        true
    } else {
        false
    };
    let target = locked.join("run.mcap");
    let err = Recorder::create(&target, "{}").unwrap_err();
    match &err {
        RecordError::Io { path, source, .. } => {
            assert_eq!(path, &target);
            assert!(
                matches!(
                    source.kind(),
                    std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::ReadOnlyFilesystem
                ),
                "{source:?}"
            );
        }
        other => panic!("expected Io, got {other:?}"),
    }
    assert!(err.to_string().contains("run.mcap"), "{err}");
    assert!(listing(&locked).is_empty());
    if mounted {
        unmount(&locked);
    }
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}
