//! Unit tests of the mission protocol, one file per concept, over the
//! shared frame builders and simulated clients of `support`.

mod catalogue;
mod download;
mod fence_rally;
mod hostile;
mod progress;
mod support;
mod upload;
