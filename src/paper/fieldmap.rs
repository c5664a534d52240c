//! Field maps of hex snapshots (Figs 11–12): written by the fieldmap work.
