//! The tsov compiler.
