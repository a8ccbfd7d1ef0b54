//! A nemesis on one host's link: every packet in or out of the host dropped with
//! probability `percent` %, by nftables' random number in the host's namespace
//! (`numgen random mod 100 < percent drop`), counted. Loss is what a kernel without
//! `sch_netem` can do to a link; delay, jitter, duplication and reordering on a link need
//! `tc netem`, which enclose does not offer (docs/faults.md, "Links between hosts").

use std::io::Write;
use std::process::{Command, Stdio};

use anyhow::{bail, Context, Result};

/// The nftables table of ours in a host's namespace.
const TABLE: &str = "enclose_nemesis";

/// `nft ARGS` in namespace `ns`, `stdin` fed to it; its stdout.
fn nft(ns: &str, args: &[&str], stdin: &str) -> Result<String> {
    let mut child = Command::new("ip")
        .args(["netns", "exec", ns, "nft"])
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .context("starting `ip netns exec ... nft`")?;
    if let Some(mut input) = child.stdin.take() {
        input
            .write_all(stdin.as_bytes())
            .context("writing nft's rules")?;
    }
    let o = child.wait_with_output().context("waiting for nft")?;
    if !o.status.success() {
        bail!(
            "nft {} in {ns}: {} (is nftables installed? `apt-get install nftables`)",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        );
    }
    Ok(String::from_utf8_lossy(&o.stdout).into_owned())
}

/// The rules that drop `percent` % of the packets both ways, counted.
fn rules(percent: u8) -> String {
    format!(
        "table inet {TABLE} {{\n\
         chain egress {{ type filter hook output priority 0; numgen random mod 100 < {percent} counter drop; }}\n\
         chain ingress {{ type filter hook input priority 0; numgen random mod 100 < {percent} counter drop; }}\n\
         }}\n"
    )
}

/// Drop `percent` % of the packets in and out of namespace `ns` from now on.
pub(super) fn loss_on(ns: &str, percent: u8) -> Result<()> {
    nft(ns, &["-f", "-"], &rules(percent)).map(drop)
}

/// Remove the loss from namespace `ns`; the packets it dropped, both ways.
pub(super) fn loss_off(ns: &str) -> Result<u64> {
    let listed = nft(ns, &["list", "table", "inet", TABLE], "")?;
    nft(ns, &["delete", "table", "inet", TABLE], "")?;
    Ok(dropped(&listed))
}

/// The packets counted in `nft list table`'s text.
fn dropped(listed: &str) -> u64 {
    listed
        .split("packets ")
        .skip(1)
        .filter_map(|rest| rest.split_whitespace().next()?.parse::<u64>().ok())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_counters_of_both_chains_are_summed() {
        let listed = "table inet enclose_nemesis {\n chain egress {\n  numgen random mod 100 < 10 counter packets 12 bytes 900 drop\n }\n chain ingress {\n  numgen random mod 100 < 10 counter packets 30 bytes 2000 drop\n }\n}\n";
        assert_eq!(dropped(listed), 42);
        assert!(rules(10).contains("mod 100 < 10 counter drop"));
    }
}
