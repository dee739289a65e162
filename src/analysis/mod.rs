//! Describing datasets and the gap between two (`kennel stats`, `kennel
//! compare`): histograms, spectra, the domain figures, their distances and charts.

pub mod charts;
pub mod domain;
pub mod gap;
pub mod histogram;
pub mod psd;
pub mod report;
