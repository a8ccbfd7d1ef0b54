//! `enclose secure-config`: the files of a secure deployment for one swarm of N agents: a
//! router config with user/password authentication and a default-deny access control list,
//! the credentials, and one client config per process. Zenoh ACL rules have no per-user
//! placeholders, hence a generator: agent k may publish only `cmd/k` and `telemetry/k` and
//! hear only `obs/k`; only the world may publish observations and the truth; the monitor
//! subscribes to everything and publishes only its status.
//!
//! The ACL acts on the router, so every process must be a client of it (no peers, no
//! scouting): peers that found each other would talk around it. Liveliness tokens pass an
//! ACL unchecked in zenoh 1.x (zenoh issue 1562): they are never used for authorisation.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use enclose_core::keys::Keys;
use rand::{Rng, SeedableRng};
use serde_json::{json, Value};

/// Arguments of `enclose secure-config`.
#[derive(Debug, clap::Args)]
pub struct SecureArgs {
    /// Number of agents.
    #[arg(long)]
    pub agents: usize,
    /// Swarm name the ACL is written for.
    #[arg(long, default_value = "secure")]
    pub swarm: String,
    /// The router's endpoint, as clients reach it.
    #[arg(long, default_value = enclose_core::session::DEFAULT_ENDPOINT)]
    pub endpoint: String,
    /// Folder to write into.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Seed for the passwords (default: from the OS; give one only for examples and tests).
    #[arg(long)]
    pub seed: Option<u64>,
}

/// One process's identity.
struct Role {
    user: String,
    password: String,
    file: String,
}

fn rule(id: &str, messages: &[&str], flows: &[&str], keys: &[String]) -> Value {
    json!({"id": id, "permission": "allow", "messages": messages, "flows": flows, "key_exprs": keys})
}

/// The router's access control: default deny, one subject per process.
fn acl(keys: &Keys, n: usize) -> Value {
    // Everyone: the liveliness tokens (start-up), the manifest (queries and replies).
    let mut rules = vec![
        rule(
            "everyone-liveliness",
            &[
                "liveliness_token",
                "declare_liveliness_subscriber",
                "liveliness_query",
            ],
            &["ingress", "egress"],
            &[keys.alive_all()],
        ),
        rule(
            "everyone-manifest-query",
            &["query"],
            &["ingress"],
            &[keys.manifest()],
        ),
        rule(
            "everyone-manifest-reply",
            &["reply"],
            &["egress"],
            &[keys.manifest()],
        ),
        // The world: publishes observations, the truth; serves the manifest; hears
        // commands and an external target.
        rule(
            "world-publish",
            &["put", "declare_queryable", "reply"],
            &["ingress"],
            &[keys.obs_all(), keys.state(), keys.manifest()],
        ),
        rule(
            "world-hear",
            &["put", "query"],
            &["egress"],
            &[keys.cmd_all(), keys.target(), keys.manifest()],
        ),
        rule(
            "world-subscribe",
            &["declare_subscriber"],
            &["ingress", "egress"],
            &[keys.cmd_all(), keys.target(), keys.obs_all(), keys.state()],
        ),
        // The monitor: hears everything, publishes only its status.
        rule(
            "monitor-hear",
            &["put", "declare_subscriber"],
            &["egress", "ingress"],
            &[keys.all()],
        ),
        rule(
            "monitor-publish",
            &["put"],
            &["ingress"],
            &[keys.monitor_status()],
        ),
    ];
    let mut subjects = vec![
        json!({"id": "world", "usernames": ["world"]}),
        json!({"id": "monitor", "usernames": ["monitor"]}),
    ];
    let mut policies = vec![
        json!({"id": "world", "subjects": ["world"], "rules": ["everyone-liveliness", "everyone-manifest-query", "everyone-manifest-reply", "world-publish", "world-hear", "world-subscribe"]}),
        json!({"id": "monitor", "subjects": ["monitor"], "rules": ["everyone-liveliness", "everyone-manifest-query", "everyone-manifest-reply", "monitor-hear"]}),
    ];
    // The monitor's `put` ingress on everything would let it publish anything: narrow it.
    if let Some(Value::Object(r)) = rules.iter_mut().find(|r| r["id"] == "monitor-hear") {
        r.insert("messages".into(), json!(["declare_subscriber"]));
    }
    rules.push(rule(
        "monitor-receive",
        &["put"],
        &["egress"],
        &[keys.all()],
    ));
    if let Some(Value::Object(pol)) = policies.get_mut(1) {
        pol.insert(
            "rules".into(),
            json!([
                "everyone-liveliness",
                "everyone-manifest-query",
                "everyone-manifest-reply",
                "monitor-hear",
                "monitor-receive",
                "monitor-publish"
            ]),
        );
    }
    for a in 0..n {
        let id = format!("agent-{a}");
        rules.push(rule(
            &format!("{id}-publish"),
            &["put"],
            &["ingress"],
            &[keys.cmd(a), keys.telemetry(a)],
        ));
        rules.push(rule(
            &format!("{id}-hear"),
            &["put", "declare_subscriber"],
            &["egress", "ingress"],
            &[keys.obs(a)],
        ));
        rules.push(rule(
            &format!("{id}-matching"),
            &["declare_subscriber"],
            &["egress"],
            &[
                keys.cmd(a),
                keys.cmd_all(),
                keys.telemetry(a),
                keys.telemetry_all(),
            ],
        ));
        subjects.push(json!({"id": id, "usernames": [id]}));
        policies.push(json!({"id": id, "subjects": [id], "rules": [
            "everyone-liveliness", "everyone-manifest-query", "everyone-manifest-reply",
            format!("{id}-publish"), format!("{id}-hear"), format!("{id}-matching")
        ]}));
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

fn password(rng: &mut rand_chacha::ChaCha8Rng) -> String {
    const ALPHABET: &[u8] = b"abcdefghijkmnopqrstuvwxyzABCDEFGHJKLMNPQRSTUVWXYZ23456789";
    (0..20)
        .map(|_| ALPHABET[rng.random_range(0..ALPHABET.len())] as char)
        .collect()
}

/// Write the deployment; returns the files written.
pub fn write(args: &SecureArgs) -> Result<Vec<PathBuf>> {
    let keys = Keys::new(&args.swarm)?;
    let mut rng = match args.seed {
        Some(s) => rand_chacha::ChaCha8Rng::seed_from_u64(s),
        None => rand_chacha::ChaCha8Rng::from_os_rng(),
    };
    let mut roles = vec![
        Role {
            user: "world".into(),
            password: password(&mut rng),
            file: "world.json5".into(),
        },
        Role {
            user: "monitor".into(),
            password: password(&mut rng),
            file: "monitor.json5".into(),
        },
    ];
    for a in 0..args.agents {
        roles.push(Role {
            user: format!("agent-{a}"),
            password: password(&mut rng),
            file: format!("agent-{a}.json5"),
        });
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut written = Vec::new();
    let mut dictionary = String::new();
    for r in &roles {
        let _ = writeln!(dictionary, "{}:{}", r.user, r.password);
    }
    let dict_path = args.out.join("users.txt");
    std::fs::write(&dict_path, &dictionary)?;
    written.push(dict_path.clone());
    let listen = args.endpoint.clone();
    let router = json!({
        "mode": "router",
        "listen": {"endpoints": [listen]},
        "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
        "transport": {"auth": {"usrpwd": {"dictionary_file": "users.txt"}}},
        "access_control": acl(&keys, args.agents),
    });
    let header = format!(
        "// enclose secure deployment for swarm `{}`, {} agents (generated by `enclose secure-config`).\n\
         // The router: user/password authentication from users.txt (a path relative to where the\n\
         // router is started), default-deny ACL. Start it with `enclose router --zenoh-config router.json5`.\n",
        args.swarm, args.agents
    );
    let path = args.out.join("router.json5");
    std::fs::write(
        &path,
        format!("{header}{}\n", serde_json::to_string_pretty(&router)?),
    )?;
    written.push(path);
    for r in &roles {
        let client = json!({
            "mode": "client",
            "connect": {"endpoints": [args.endpoint], "timeout_ms": 30000},
            "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
            "transport": {"auth": {"usrpwd": {"user": r.user, "password": r.password}}},
        });
        let path = args.out.join(&r.file);
        std::fs::write(
            &path,
            format!(
                "// enclose client `{}` of swarm `{}`: `--zenoh-config {}`.\n{}\n",
                r.user,
                args.swarm,
                r.file,
                serde_json::to_string_pretty(&client)?
            ),
        )?;
        written.push(path);
    }
    Ok(written)
}
