//! Training: the loop shared by teacher and student, best-of-several starts, decoder-only
//! transfer, and the pieces the loop is made of (batches, loss, LR schedule, plateau, early
//! stopping).

pub mod batch;
pub mod early_stop;
pub mod freeze;
pub mod loss;
pub mod plateau;
pub mod restarts;
pub mod schedule;
pub mod spec;
pub mod student;
pub mod trainer;
