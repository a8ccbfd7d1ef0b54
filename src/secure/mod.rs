//! `enclose secure-config`: the files of a secure deployment for one swarm of N agents: a
//! router config with user/password authentication and a default-deny access control list,
//! the credentials, and one client config per process. Zenoh ACL rules have no per-user
//! placeholders, hence a generator: agent k may publish only `cmd/k` (which carries its
//! telemetry) and hear only `obs/k`; only the world may publish observations and the truth; the monitor
//! subscribes to everything and publishes only its status.
//!
//! The ACL acts on the router, so every process must be a client of it (no peers, no
//! scouting): peers that found each other would talk around it. Liveliness tokens pass an
//! ACL unchecked in zenoh 1.x (zenoh issue 1562): they are never used for authorisation.

mod tls;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use enclose_core::keys::{Keys, Role as KeyRole};
use rand::{Rng, SeedableRng};
use serde_json::{json, Value};

/// Arguments of `enclose secure-config`.
#[derive(Debug, clap::Args)]
pub struct SecureArgs {
    /// Number of agents (at least 1).
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub agents: usize,
    /// Swarm name the ACL is written for.
    #[arg(long, default_value = "secure")]
    pub swarm: String,
    /// The router's endpoint, as clients reach it.
    #[arg(long, default_value = enclose_node::session::DEFAULT_ENDPOINT)]
    pub endpoint: String,
    /// Folder to write into.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Seed for the passwords (default: from the OS; give one only for examples and tests).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Mutual TLS on top: a CA of the swarm's own, a certificate and key per process, the
    /// router accepting only clients this CA signed, over QUIC (`quic/HOST:PORT`; the
    /// default endpoint becomes `quic/127.0.0.1:7447`) or TLS over TCP (`tls/HOST:PORT`,
    /// which zenoh 1.10 breaks under a swarm's two-way load: see docs/secure.md).
    #[arg(long)]
    pub tls: bool,
    /// With `--tls`: more names (DNS or IP) clients may reach the router by, besides the
    /// endpoint's host (comma-separated).
    #[arg(long, value_delimiter = ',', requires = "tls", value_name = "NAMES")]
    pub tls_names: Vec<String>,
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
/// The rules every process gets: hearing every liveliness token (subscribing, querying, and
/// the tokens coming to it), the manifest (queries and replies). Declaring a token is each
/// subject's own rule ([`presence_rule`]), for its own token only.
const COMMON: [&str; 4] = [
    "everyone-liveliness",
    "everyone-liveliness-hear",
    "everyone-manifest-query",
    "everyone-manifest-reply",
];

fn common_rules(keys: &Keys) -> Vec<Value> {
    vec![
        rule(
            COMMON[0],
            &["declare_liveliness_subscriber", "liveliness_query"],
            &["ingress", "egress"],
            &[keys.alive_all()],
        ),
        rule(
            "everyone-liveliness-hear",
            &["liveliness_token"],
            &["egress"],
            &[keys.alive_all()],
        ),
        rule(COMMON[2], &["query"], &["ingress"], &[keys.manifest()]),
        rule(COMMON[3], &["reply"], &["egress"], &[keys.manifest()]),
    ]
}

/// Subject `id` may declare only its own liveliness token, `alive/<role>/<k>`: presence
/// cannot be forged by another subject's credentials (a forged agent token would keep a
/// dead agent "present", a forged world or monitor token would fake them).
fn presence_rule(keys: &Keys, id: &str, role: KeyRole, k: usize) -> Value {
    rule(
        &format!("{id}-presence"),
        &["liveliness_token"],
        &["ingress"],
        &[keys.alive(role, k)],
    )
}

/// The world publishes observations and the truth, serves the manifest, hears commands and
/// an external target.
fn world_rules(keys: &Keys) -> Vec<Value> {
    vec![
        rule(
            "world-publish",
            &["put", "declare_queryable", "reply"],
            &["ingress"],
            &[
                keys.obs_all(),
                keys.state(),
                keys.manifest(),
                keys.recent_states(),
            ],
        ),
        rule(
            "world-hear",
            &["put", "query"],
            &["egress"],
            &[
                keys.cmd_all(),
                keys.target(),
                keys.manifest(),
                keys.recent_states(),
            ],
        ),
        rule(
            "world-subscribe",
            &["declare_subscriber"],
            &["ingress", "egress"],
            &[keys.cmd_all(), keys.target(), keys.obs_all(), keys.state()],
        ),
        presence_rule(keys, "world", KeyRole::World, 0),
        // Zenoh (1.10) filters the replies to a liveliness query by the querier's own
        // permission to declare those tokens, and the world asks the router who is there
        // (`world/src/router.rs`, after a vanished token or a late command): it holds that
        // permission for every token. The world is the run's trusted centre (it integrates
        // the motion and decides whom to wait for); agents and the monitor may not.
        rule(
            "world-presence-query",
            &["liveliness_token"],
            &["ingress"],
            &[keys.alive_all()],
        ),
    ]
}

/// The monitor hears everything and publishes only its status (its subscriptions go both
/// ways; puts only to it).
fn monitor_rules(keys: &Keys) -> Vec<Value> {
    vec![
        rule(
            "monitor-hear",
            &["declare_subscriber"],
            &["egress", "ingress"],
            &[keys.all()],
        ),
        rule(
            "monitor-publish",
            &["put"],
            &["ingress"],
            &[keys.monitor_status()],
        ),
        rule("monitor-receive", &["put"], &["egress"], &[keys.all()]),
        // A successor asks the world for the states it missed.
        rule(
            "monitor-recover",
            &["query"],
            &["ingress"],
            &[keys.recent_states()],
        ),
        rule(
            "monitor-recovered",
            &["reply"],
            &["egress"],
            &[keys.recent_states()],
        ),
        presence_rule(keys, "monitor", KeyRole::Monitor, 0),
    ]
}

/// Agent `a` publishes only its command (which carries its telemetry) and hears only its
/// observations.
fn agent_rules(keys: &Keys, a: usize, id: &str) -> Vec<Value> {
    vec![
        rule(
            &format!("{id}-publish"),
            &["put"],
            &["ingress"],
            &[keys.cmd(a)],
        ),
        rule(
            &format!("{id}-hear"),
            &["put", "declare_subscriber"],
            &["egress", "ingress"],
            &[keys.obs(a)],
        ),
        rule(
            &format!("{id}-matching"),
            &["declare_subscriber"],
            &["egress"],
            &[keys.cmd(a), keys.cmd_all()],
        ),
        presence_rule(keys, id, KeyRole::Agent, a),
    ]
}

/// The user `id` and the policy giving it the common rules and `own`.
fn subject_and_policy(id: &str, own: &[String]) -> (Value, Value) {
    let rules: Vec<String> = COMMON
        .iter()
        .map(|r| r.to_string())
        .chain(own.iter().cloned())
        .collect();
    (
        json!({"id": id, "usernames": [id]}),
        json!({"id": id, "subjects": [id], "rules": rules}),
    )
}

/// The default-deny access control list for `n` agents.
fn acl(keys: &Keys, n: usize) -> Value {
    let mut rules = common_rules(keys);
    rules.extend(world_rules(keys));
    rules.extend(monitor_rules(keys));
    let names = |v: &[Value]| -> Vec<String> {
        v.iter()
            .filter_map(|r| r["id"].as_str().map(str::to_string))
            .collect()
    };
    let mut members = vec![
        subject_and_policy("world", &names(&world_rules(keys))),
        subject_and_policy("monitor", &names(&monitor_rules(keys))),
    ];
    for a in 0..n {
        let id = format!("agent-{a}");
        let own = agent_rules(keys, a, &id);
        members.push(subject_and_policy(&id, &names(&own)));
        rules.extend(own);
    }
    let (subjects, policies): (Vec<Value>, Vec<Value>) = members.into_iter().unzip();
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

/// The router file's `transport.link.tx`: the deep transmit queues every enclose router has
/// (`enclose_node::session::TX_QUEUE_BATCHES`, which says why).
fn tx_queues() -> Value {
    let size: serde_json::Map<String, Value> = enclose_node::session::TX_QUEUE_BATCHES
        .iter()
        .map(|(priority, batches)| (priority.to_string(), json!(batches)))
        .collect();
    json!({"queue": {"size": size}})
}

fn password(rng: &mut rand_chacha::ChaCha8Rng) -> String {
    const ALPHABET: &[u8] = b"abcdefghijkmnopqrstuvwxyzABCDEFGHJKLMNPQRSTUVWXYZ23456789";
    (0..20)
        .map(|_| ALPHABET[rng.random_range(0..ALPHABET.len())] as char)
        .collect()
}

/// Every process's identity: the world, the monitor, each agent.
fn roles(agents: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<Role> {
    let mut users = vec!["world".to_string(), "monitor".to_string()];
    users.extend((0..agents).map(|a| format!("agent-{a}")));
    users
        .into_iter()
        .map(|user| Role {
            file: format!("{user}.json5"),
            password: password(rng),
            user,
        })
        .collect()
}

/// The endpoint clients reach the router at, checked against `--tls`.
fn endpoint(args: &SecureArgs) -> Result<String> {
    let default = enclose_node::session::DEFAULT_ENDPOINT;
    let secured = args.endpoint.starts_with("tls/") || args.endpoint.starts_with("quic/");
    if args.tls && args.endpoint.starts_with("tls/") {
        tracing::warn!(
            "TLS over TCP (`tls/`) drops links under a swarm's two-way traffic in zenoh 1.10 \
             (zenoh issue 2557: a lockstep run of 8 agents lost its links 224-432 times in 3000 \
             ticks here and failed); `quic/` carries the same mutual TLS and held"
        );
    }
    match (args.tls, secured) {
        (true, true) | (false, false) => Ok(args.endpoint.clone()),
        (true, false) if args.endpoint == default => Ok(default.replacen("tcp/", "quic/", 1)),
        (true, false) => bail!(
            "--endpoint {} is not a TLS endpoint: with --tls give `quic/HOST:PORT` (or `tls/HOST:PORT`)",
            args.endpoint
        ),
        (false, true) => bail!(
            "--endpoint {} is a TLS endpoint: add --tls for the certificates",
            args.endpoint
        ),
    }
}

/// Write `value` as a JSON5 file with a `//` comment on top.
fn write_json5(
    path: &Path,
    comment: &str,
    value: &Value,
    written: &mut Vec<PathBuf>,
) -> Result<()> {
    std::fs::write(
        path,
        format!("{comment}{}\n", serde_json::to_string_pretty(value)?),
    )
    .with_context(|| format!("writing {}", path.display()))?;
    written.push(path.to_path_buf());
    Ok(())
}

/// A secret file, readable by its owner only.
fn write_secret(path: &Path, text: &str, written: &mut Vec<PathBuf>) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600))?;
    written.push(path.to_path_buf());
    Ok(())
}

/// The certificates, in `tls/`: the CA's, then the router's and each role's with their keys.
/// Returns the CA's PEM and the router's identity and each role's, in order.
fn certificates(
    args: &SecureArgs,
    endpoint: &str,
    roles: &[Role],
    written: &mut Vec<PathBuf>,
) -> Result<(String, tls::Identity, Vec<tls::Identity>)> {
    let dir = args.out.join("tls");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let ca = tls::Authority::new(&args.swarm)?;
    let ca_pem = ca.cert_pem();
    std::fs::write(dir.join("ca.pem"), &ca_pem)?;
    written.push(dir.join("ca.pem"));
    let mut names: Vec<String> = tls::endpoint_host(endpoint).into_iter().collect();
    names.extend(args.tls_names.iter().cloned());
    let router = ca.issue("router", Some(&names))?;
    let keep = |name: &str, id: &tls::Identity, written: &mut Vec<PathBuf>| -> Result<()> {
        std::fs::write(dir.join(format!("{name}.pem")), &id.cert_pem)?;
        written.push(dir.join(format!("{name}.pem")));
        write_secret(&dir.join(format!("{name}-key.pem")), &id.key_pem, written)
    };
    keep("router", &router, written)?;
    let mut clients = Vec::new();
    for r in roles {
        let id = ca.issue(&r.user, None)?;
        keep(&r.user, &id, written)?;
        clients.push(id);
    }
    Ok((ca_pem, router, clients))
}

/// Write the deployment; returns the files written.
pub fn write(args: &SecureArgs) -> Result<Vec<PathBuf>> {
    let keys = Keys::new(&args.swarm)?;
    let endpoint = endpoint(args)?;
    let mut rng = match args.seed {
        Some(s) => rand_chacha::ChaCha8Rng::seed_from_u64(s),
        None => rand_chacha::ChaCha8Rng::from_os_rng(),
    };
    let roles = roles(args.agents, &mut rng);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut written = Vec::new();
    let mut dictionary = String::new();
    for r in &roles {
        let _ = writeln!(dictionary, "{}:{}", r.user, r.password);
    }
    write_secret(&args.out.join("users.txt"), &dictionary, &mut written)?;
    let pki = if args.tls {
        Some(certificates(args, &endpoint, &roles, &mut written)?)
    } else {
        None
    };
    let mut router = json!({
        "mode": "router",
        "listen": {"endpoints": [endpoint]},
        "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
        "transport": {
            "auth": {"usrpwd": {"dictionary_file": "users.txt"}},
            "link": {"tx": tx_queues()},
        },
        "access_control": acl(&keys, args.agents),
    });
    if let Some((ca, id, _)) = &pki {
        router["transport"]["link"]["tls"] = tls::listen_section(ca, id);
    }
    let header = format!(
        "// enclose secure deployment for swarm `{}`, {} agents (generated by `enclose secure-config`).\n\
         // The router: user/password authentication from users.txt (a path relative to where the\n\
         // router is started), default-deny ACL{}. Start it with `enclose router --zenoh-config router.json5`.\n",
        args.swarm,
        args.agents,
        if pki.is_some() { ", mutual TLS (its certificate and the CA are inside)" } else { "" }
    );
    write_json5(
        &args.out.join("router.json5"),
        &header,
        &router,
        &mut written,
    )?;
    for (i, r) in roles.iter().enumerate() {
        let mut client = json!({
            "mode": "client",
            "connect": {"endpoints": [endpoint], "timeout_ms": 30000},
            "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
            "transport": {"auth": {"usrpwd": {"user": r.user, "password": r.password}}},
        });
        if let Some((ca, _, ids)) = &pki {
            client["transport"]["link"] = json!({"tls": tls::connect_section(ca, &ids[i])});
        }
        let comment = format!(
            "// enclose client `{}` of swarm `{}`: `--zenoh-config {}`{}.\n",
            r.user,
            args.swarm,
            r.file,
            if pki.is_some() {
                " (holds its TLS key: keep it private)"
            } else {
                ""
            }
        );
        write_json5(&args.out.join(&r.file), &comment, &client, &mut written)?;
    }
    Ok(written)
}
