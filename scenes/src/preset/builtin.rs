//! The presets shipped inside the crate (`scenes/presets/*.toml`).

/// `(name, TOML text)` of every shipped preset, in the order `Preset::names` lists them.
pub(crate) const SHIPPED: &[(&str, &str)] = &[
    ("builtin", include_str!("../../presets/builtin.toml")),
    ("ycbv", include_str!("../../presets/ycbv.toml")),
    ("lm", include_str!("../../presets/lm.toml")),
    ("ycbv_pbr", include_str!("../../presets/ycbv_pbr.toml")),
    ("lm_pbr", include_str!("../../presets/lm_pbr.toml")),
];

/// The names of the shipped presets.
pub(crate) const NAMES: &[&str] = &["builtin", "ycbv", "lm", "ycbv_pbr", "lm_pbr"];

/// The TOML text of the shipped preset `name`.
pub(crate) fn text(name: &str) -> Option<&'static str> {
    SHIPPED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The origin recorded for a shipped preset, shown in its errors.
pub(crate) fn origin(name: &str) -> String {
    format!("built-in preset \"{name}\"")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_match_the_table() {
        let from_table: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
        assert_eq!(from_table, NAMES);
    }
}
