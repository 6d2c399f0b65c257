//! tsov simulation.
