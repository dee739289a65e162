//! Report output shared by the analysis commands: charts.

pub mod chart;
