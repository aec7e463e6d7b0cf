//! The fuzz targets' bodies, in one plain file that the stable regression test includes too.

pub mod targets;
