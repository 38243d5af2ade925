//! The paper's figures and tables: each id has one experiment file in `experiments/`, embedded
//! here so the binary is self-contained (`reproduce <id>`).

/// One reproducible item.
#[derive(Debug, Clone, Copy)]
pub struct Item {
    pub id: &'static str,
    pub file: &'static str,
    pub text: &'static str,
    pub what: &'static str,
}

macro_rules! item {
    ($id:literal, $what:literal) => {
        Item {
            id: $id,
            file: concat!("experiments/", $id, ".toml"),
            text: include_str!(concat!("../../experiments/", $id, ".toml")),
            what: $what,
        }
    };
}

/// In the order `reproduce all` runs them.
pub const ITEMS: &[Item] = &[
    item!(
        "table1",
        "simulation parameters as resolved from the configuration"
    ),
    item!(
        "fig-extended-slopes",
        "original x slopes, Hudgin-extended, Gerchberg 3 iterations"
    ),
    item!(
        "fig-ops",
        "operations vs N (Eq. 8) and measured time per frame"
    ),
    item!("fig-ol-strehl", "open-loop K Strehl vs Gerchberg iteration"),
    item!("fig-ol-psd", "open-loop turbulent and residual PSDs"),
    item!("fig-ol-noise", "open-loop noise propagation vs iteration"),
    item!("fig-cl-strehl", "closed-loop K Strehl vs iteration"),
    item!("fig-cl-noise", "closed-loop noise propagation vs iteration"),
    item!(
        "fig-cl-stability",
        "short-exposure Strehl vs closed-loop step (2000 steps)"
    ),
    item!("fig-cl-psf", "long-exposure PSFs and contrast profiles"),
];

pub fn find(id: &str) -> Option<&'static Item> {
    ITEMS.iter().find(|i| i.id == id)
}
