//! The size limits of [`crate::limits`]: item counts before anything is resolved, and the
//! controller's estimated size once the horizon is known.

use super::{Res, Validator};
use crate::limits::{self, Dims};
use crate::parse::{AstFile, Item};
use crate::spec::{Horizon, Pos};

impl Validator<'_> {
    /// Rejects more states, inputs, params, outputs or constraints than the limits allow,
    /// at the first declaration over the limit.
    pub(super) fn item_counts(&self, ast: &AstFile) -> Res<()> {
        const KINDS: [(&str, usize); 5] = [
            ("states", limits::MAX_STATES),
            ("inputs", limits::MAX_INPUTS),
            ("params", limits::MAX_PARAMS),
            ("outputs", limits::MAX_OUTPUTS),
            ("path constraints", limits::MAX_CONSTRAINTS),
        ];
        let mut counts = [0usize; 5];
        for it in &ast.items {
            let (k, pos) = match &it.item {
                Item::State(n, _) => (0, n.pos),
                Item::Input(n, _, _) => (1, n.pos),
                Item::Param(n, _) => (2, n.pos),
                Item::Output(n, _) => (3, n.pos),
                Item::Constraint { name, .. } => (4, name.pos),
                _ => continue,
            };
            counts[k] += 1;
            let (what, max) = KINDS[k];
            if counts[k] > max {
                return Err(self.err(
                    pos,
                    format!("a model may declare at most {max} {what} (the limit is {max})"),
                ));
            }
        }
        Ok(())
    }

    /// Rejects a horizon whose controller would exceed
    /// [`limits::MAX_CONTROLLER_BYTES`].
    pub(super) fn controller_size(&self, d: Dims, h: &Horizon, hpos: Pos) -> Res<()> {
        let max = limits::MAX_CONTROLLER_BYTES;
        match limits::controller_bytes(d) {
            Some(b) if b <= max => Ok(()),
            est => Err(self.err(
                hpos,
                format!(
                    "the controller would take {} (N = {}, Tc = {}, {} states, {} inputs, {} path \
                     constraints); the limit is {} MiB: shorten the horizon or `Tc`",
                    est.map_or("more than usize::MAX bytes".to_string(), |b| format!(
                        "about {} MiB",
                        b.div_ceil(1 << 20)
                    )),
                    h.n,
                    h.tc,
                    d.nx,
                    d.nu,
                    d.nh,
                    max >> 20
                ),
            )),
        }
    }
}
