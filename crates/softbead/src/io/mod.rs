//! Writers for ParaView (VTU/PVD) and tables (CSV); pure functions over `std::io::Write`.

pub mod csv;
pub mod vtu;
