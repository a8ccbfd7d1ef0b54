//! The clients we did not write, installed on first use: Python's `eclipse-zenoh`, `mcap` and
//! `zenoh-ros2-sdk` (tests/ros2.rs's robots) with the agent kit in `target/pyenv`, and the
//! Foxglove Node packages in `target/npm`.
//!
//! A test that needs one calls [`python`] or [`node_modules`] as its first line, before it
//! starts any process: the first call of a test binary installs (a minute or two on a fresh
//! clone), and a run started before it would be over by the time its client connects. The
//! install happens once per binary (a `OnceLock`; tests run on parallel threads) and once
//! across binaries (an exclusive `flock` on `target/<what>.lock`, held while checking and
//! installing: several test binaries may start at once). A failed install fails every test
//! that needs it, with the command to run by hand; nothing is skipped.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use nix::fcntl::{Flock, FlockArg};

use super::repo;

/// The Python interpreter with the interop clients of `tests/python/requirements.txt` and the
/// agent kit of `python/` (editable, so it is the checkout's): `$ENCLOSE_PYTHON` if set,
/// else `target/pyenv`, made on first use. Panics, naming the command to run, when that
/// cannot be done.
pub fn python() -> PathBuf {
    static PYTHON: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    match PYTHON.get_or_init(bootstrap_python) {
        Ok(p) => p.clone(),
        Err(e) => panic!("{e}"),
    }
}

/// `target/npm/node_modules` with the packages of `tests/foxglove/package.json`, installed on
/// first use with `npm ci` from its lock file. Panics, naming the command to run, when Node
/// or npm is missing or the install fails.
pub fn node_modules() -> PathBuf {
    static MODULES: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    match MODULES.get_or_init(bootstrap_npm) {
        Ok(p) => p.clone(),
        Err(e) => panic!("{e}"),
    }
}

/// Hold an exclusive lock on `target/<name>.lock` (made if need be) until dropped.
fn lock(name: &str) -> Result<Flock<File>, String> {
    let target = repo().join("target");
    std::fs::create_dir_all(&target).map_err(|e| format!("creating {}: {e}", target.display()))?;
    let path = target.join(format!("{name}.lock"));
    let file = File::create(&path).map_err(|e| format!("creating {}: {e}", path.display()))?;
    Flock::lock(file, FlockArg::LockExclusive)
        .map_err(|(_, e)| format!("locking {}: {e}", path.display()))
}

/// Run `cmd`; its output, or what went wrong with the command line and its output.
fn run(mut cmd: Command) -> Result<Output, String> {
    let shown = format!("{cmd:?}");
    let o = cmd
        .output()
        .map_err(|e| format!("`{shown}` could not be started: {e}"))?;
    if o.status.success() {
        Ok(o)
    } else {
        Err(format!(
            "`{shown}` failed ({}):\n{}{}",
            o.status,
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ))
    }
}

/// What the venv was last made from: the requirements and the kit's project file. A change
/// to either installs again.
fn python_wants() -> Result<String, String> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()));
    Ok(read(&repo().join("tests/python/requirements.txt"))?
        + &read(&repo().join("python/pyproject.toml"))?)
}

fn bootstrap_python() -> Result<PathBuf, String> {
    let imports = ["-c", "import zenoh, mcap, enclose_kit, zenoh_ros2_sdk"];
    if let Ok(p) = std::env::var("ENCLOSE_PYTHON") {
        let mut check = Command::new(&p);
        check.args(imports);
        run(check).map_err(|e| {
            format!("ENCLOSE_PYTHON={p} cannot import the interop clients and the kit: {e}")
        })?;
        return Ok(PathBuf::from(p));
    }
    let venv = repo().join("target/pyenv");
    let py = venv.join("bin/python");
    let stamp = venv.join("enclose-installed-from.txt");
    let fix = format!(
        "python3 -m venv {0} && {0}/bin/pip install -r tests/python/requirements.txt -e python \
         (Debian: apt-get install python3-venv first)",
        venv.display()
    );
    let _lock = lock("pyenv")?;
    let wants = python_wants()?;
    let ready = || {
        let mut check = Command::new(&py);
        check.args(imports);
        run(check).is_ok()
    };
    if std::fs::read_to_string(&stamp).is_ok_and(|s| s == wants) && ready() {
        return Ok(py);
    }
    eprintln!(
        "bootstrap: installing the Python interop clients and the agent kit into {} (once)",
        venv.display()
    );
    let failed =
        |e: String| format!("cannot make the Python env of the interop tests: {e}\nrun: {fix}");
    if !py.exists() {
        let mut make = Command::new("python3");
        make.args(["-m", "venv"]).arg(&venv);
        run(make).map_err(failed)?;
    }
    let mut install = Command::new(&py);
    install
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "-r",
        ])
        .arg(repo().join("tests/python/requirements.txt"))
        .arg("-e")
        .arg(repo().join("python"));
    run(install).map_err(failed)?;
    let mut check = Command::new(&py);
    check.args(imports);
    run(check).map_err(failed)?;
    std::fs::write(&stamp, wants).map_err(|e| format!("{}: {e}", stamp.display()))?;
    Ok(py)
}

fn bootstrap_npm() -> Result<PathBuf, String> {
    let prefix = repo().join("target/npm");
    let modules = prefix.join("node_modules");
    let source = repo().join("tests/foxglove");
    let fix = format!(
        "cp tests/foxglove/package.json tests/foxglove/package-lock.json {0}/ && npm ci --prefix {0} \
         (Debian: apt-get install nodejs npm first)",
        prefix.display()
    );
    let _lock = lock("npm")?;
    let read = |p: &Path| std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()));
    let want = read(&source.join("package-lock.json"))?;
    // Every package of package.json loads (`ws` and the client through the client's needs).
    let ready = || {
        let mut check = Command::new("node");
        check
            .args([
                "-e",
                "require('@foxglove/schemas/jsonschema'); require('ajv/dist/2020'); \
                 require('@foxglove/ws-protocol'); require('ws')",
            ])
            .env("NODE_PATH", &modules);
        run(check)
    };
    let installed = std::fs::read(prefix.join("package-lock.json")).ok();
    if installed.as_ref() == Some(&want) && ready().is_ok() {
        return Ok(modules);
    }
    eprintln!(
        "bootstrap: installing the Foxglove tests' Node packages into {} (once)",
        prefix.display()
    );
    let failed =
        |e: String| format!("cannot install the Foxglove tests' Node packages: {e}\nrun: {fix}");
    std::fs::create_dir_all(&prefix).map_err(|e| failed(format!("{}: {e}", prefix.display())))?;
    for f in ["package.json", "package-lock.json"] {
        std::fs::copy(source.join(f), prefix.join(f))
            .map_err(|e| failed(format!("copying {f}: {e}")))?;
    }
    let mut install = Command::new("npm");
    install
        .args(["ci", "--no-audit", "--no-fund", "--silent", "--prefix"])
        .arg(&prefix);
    run(install).map_err(failed)?;
    ready().map_err(failed)?;
    Ok(modules)
}
