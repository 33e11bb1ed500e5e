//! nanou-io: the one output discipline of every nanou verb, so that no command loses a user's
//! data or leaves a partial file under its final name.
//!
//! * [`write_atomic`]: a file is written beside its target, fsynced and renamed over it.
//! * [`StagedDir`]: a folder is built under a hidden sibling and published by one rename; an
//!   occupied target is refused or [set aside](set_aside) as `NAME.old-<time>`, never deleted.
//! * [`refuse_overlap`]: an output that equals, contains or lies inside an input is refused.
//! * [`RunLock`]: an exclusive lock on a run folder, naming the pid that holds it.

mod error;
mod atomic_file;
mod durability;
mod overlap;
mod run_lock;
mod set_aside;
mod staged_dir;
mod temp_name;

pub use atomic_file::write_atomic;
pub use error::{Error, Result};
pub use overlap::{Role, refuse_overlap};
pub use run_lock::{LOCK_FILE, RunLock};
pub use set_aside::set_aside;
pub use staged_dir::{IfOccupied, StagedDir, is_occupied};
pub use temp_name::is_temp_name;
