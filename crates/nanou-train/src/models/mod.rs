//! The networks: the Nano-U student (fake-quantized, BN folded) and the BU-Net teacher, with
//! their blocks and the seeded, reproducible initialisation.

pub mod bunet;
pub mod dwsep;
pub mod init;
pub mod nano_u;
pub mod teacher_dwsep;
