//! docs/CONFIG.md is generated from the config registry and must not drift:
//! regenerate it with `UPDATE_DOCS=1 cargo test --release -p softbead-cli --test config_reference`.

use softbead_cli::config;

#[test]
fn docs_config_md_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/CONFIG.md");
    let generated = format!(
        "<!-- Generated from crates/softbead-cli/src/config/registry.rs by the \
         config_reference test; do not edit by hand. -->\n\n{}",
        config::config_reference_markdown()
    );
    if std::env::var_os("UPDATE_DOCS").is_some() {
        std::fs::write(path, &generated).expect("write docs/CONFIG.md");
    }
    let current = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        current == generated,
        "docs/CONFIG.md is out of date: rerun with UPDATE_DOCS=1"
    );
}
