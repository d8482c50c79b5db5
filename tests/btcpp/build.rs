//! Builds the real BehaviorTree.CPP 4.10 from the vendored archive, and our loader on top of it.
//!
//! The archive `third_party/BehaviorTree.CPP-4.10.0.tar.gz` is unpacked into `OUT_DIR` (with
//! `flate2` and `tar`, no shell), and compiled with `cc` the way upstream's CMakeLists.txt
//! builds the library without ROS (ament) and with its vendored dependencies:
//! - the sources of `BT_SOURCE` (every `src/**/*.cpp`) but the two loggers that need ZeroMQ and
//!   SQLite (`BTCPP_GROOT_INTERFACE`, `BTCPP_SQLITE_LOGGING` off: `groot2_publisher.cpp`,
//!   `bt_sqlite_logger.cpp`), the Windows `shared_library_WIN.cpp`, and
//!   `controls/manual_node.cpp`, which upstream does not list (it needs ncurses);
//! - `3rdparty/tinyxml2/tinyxml2.cpp`, and `3rdparty/minitrace/minitrace.cpp` with
//!   `MTR_ENABLED` (a private definition of that target upstream, so it goes through a one-line
//!   wrapper here instead of reaching the other files);
//! - include paths: `include/` (public), and the header-only `3rdparty/` targets the library
//!   links privately (minitrace, tinyxml2, minicoro, flatbuffers); the release generates no
//!   config header, and its script parser needs no lexy;
//! - C++17, `BTCPP_LIBRARY_VERSION="4.10.0"` (upstream's public definition), `-O1` and no debug
//!   info whatever the profile (the tests tick small trees; the build time is what counts), and
//!   upstream's warnings off (`-w`);
//! - `NDEBUG`, as upstream's default build type (Release) has it: 4.10.0's `TimerQueue` (the
//!   timer of `Timeout`, `Delay`, `Sleep`) asserts `m_items.size() == 0` when its worker thread
//!   exits, which a shutdown race breaks when a tree is destroyed while a timer is pending —
//!   an abort in a build with assertions (upstream pull request #1200, after 4.10.0).
//!
//! `loader.cpp` is compiled separately with warnings on. The library is compiled again only
//! when the archive, this script or the compiler settings change (a stamp file in `OUT_DIR`
//! records them), so editing the loader rebuilds the loader alone.
//!
//! Under Clippy (`RUSTC_WORKSPACE_WRAPPER` is `clippy-driver`) nothing is compiled: Clippy
//! links nothing, so it checks the Rust code as if the library were there.
//!
//! Without the archive (a checkout that lost it) nothing is compiled: the build sets
//! `cfg(btcpp_missing)`, and every test prints a loud SKIPPED line — and fails when `CI` is set
//! (see `policyc_btcpp::skip_without_btcpp`).

use std::env;
use std::fs;
use std::path::{Path, PathBuf};

const VERSION: &str = "4.10.0";

/// Sources of `src/` that upstream's `BT_SOURCE` leaves out in this configuration.
const SKIPPED_SOURCES: &[&str] =
    &["groot2_publisher.cpp", "bt_sqlite_logger.cpp", "shared_library_WIN.cpp", "manual_node.cpp"];

fn main() {
    println!("cargo::rustc-check-cfg=cfg(btcpp_missing)");
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-changed=loader.cpp");
    let manifest = PathBuf::from(env::var("CARGO_MANIFEST_DIR").expect("Cargo sets CARGO_MANIFEST_DIR"));
    let third_party = manifest.join("../../third_party");
    let third_party = third_party.canonicalize().unwrap_or(third_party);
    // The folder, not the file: a directory is scanned, so adding the archive later reruns this.
    println!("cargo::rerun-if-changed={}", third_party.display());
    let archive = third_party.join(format!("BehaviorTree.CPP-{VERSION}.tar.gz"));
    println!("cargo::rustc-env=POLICYC_BTCPP_ARCHIVE={}", archive.display());
    let out = PathBuf::from(env::var("OUT_DIR").expect("Cargo sets OUT_DIR"));
    let source = out.join(format!("BehaviorTree.CPP-{VERSION}"));
    // What the tests need to compile C++ against the library themselves (`policyc_btcpp::cxx`):
    // where it is, and the compiler command the loader is built with. Set in every
    // configuration (empty when nothing is compiled), since the crate reads them with `env!`.
    println!("cargo::rustc-env=POLICYC_BTCPP_OUT_DIR={}", out.display());
    println!("cargo::rustc-env=POLICYC_BTCPP_SOURCE={}", source.display());
    // Clippy only type-checks (nothing links), and its wrapper gives this script an OUT_DIR of
    // its own: compiling the library there would only cost minutes.
    let clippy = env::var_os("RUSTC_WORKSPACE_WRAPPER")
        .is_some_and(|wrapper| wrapper.to_string_lossy().contains("clippy"));
    let compiler = (archive.is_file() && !clippy).then(|| common_build(&source).get_compiler());
    let (cxx, cxx_args) = match &compiler {
        Some(tool) => (
            tool.path().display().to_string(),
            tool.args()
                .iter()
                .map(|arg| arg.to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("\u{1f}"),
        ),
        None => (String::new(), String::new()),
    };
    println!("cargo::rustc-env=POLICYC_BTCPP_CXX={cxx}");
    println!("cargo::rustc-env=POLICYC_BTCPP_CXX_ARGS={cxx_args}");
    if !archive.is_file() {
        println!(
            "cargo::warning=BehaviorTree.CPP archive missing at {}: the policyc-btcpp tests will be SKIPPED",
            archive.display()
        );
        println!("cargo::rustc-cfg=btcpp_missing");
        return;
    }
    if clippy {
        return;
    }

    let stamp_path = out.join("behaviortree_cpp.stamp");
    let stamp = stamp(&archive, &manifest.join("build.rs"));
    let library_is_current = fs::read_to_string(&stamp_path).is_ok_and(|old| old == stamp)
        && out.join("libbehaviortree_cpp.a").is_file()
        && source.join("include").is_dir();
    if !library_is_current {
        let _ = fs::remove_file(&stamp_path);
        unpack(&archive, &out, &source);
    }

    // The loader first: its archive comes before the library's on the link line.
    let mut loader = common_build(&source);
    loader.file(manifest.join("loader.cpp")).warnings(true).extra_warnings(true);
    loader.compile("policyc_btcpp_loader");

    if library_is_current {
        // What `cc` would print for the library it built the last time.
        println!("cargo::rustc-link-search=native={}", out.display());
        println!("cargo::rustc-link-lib=static=behaviortree_cpp");
        return;
    }
    let mut sources = Vec::new();
    collect_sources(&source.join("src"), &mut sources);
    sources.retain(|path| {
        let name = path.file_name().and_then(|name| name.to_str()).unwrap_or_default();
        !SKIPPED_SOURCES.contains(&name)
    });
    sources.sort();
    sources.push(source.join("3rdparty/tinyxml2/tinyxml2.cpp"));
    let minitrace = out.join("minitrace_enabled.cpp");
    fs::write(&minitrace, "// MTR_ENABLED is private to upstream's minitrace target.\n#define MTR_ENABLED True\n#include \"minitrace.cpp\"\n")
        .expect("write the minitrace wrapper into OUT_DIR");
    sources.push(minitrace);

    let mut library = common_build(&source);
    library.files(&sources).warnings(false).flag("-w").cargo_warnings(false);
    library.compile("behaviortree_cpp");
    fs::write(&stamp_path, stamp).expect("write the stamp into OUT_DIR");
}

/// What the compiled library depends on besides its sources: the archive, this script, the
/// compiler and its flags from the environment.
fn stamp(archive: &Path, script: &Path) -> String {
    use std::hash::{DefaultHasher, Hash, Hasher};
    let mut hasher = DefaultHasher::new();
    fs::read(archive).unwrap_or_else(|err| panic!("read {}: {err}", archive.display())).hash(&mut hasher);
    fs::read(script).unwrap_or_else(|err| panic!("read {}: {err}", script.display())).hash(&mut hasher);
    // `cc` itself asks Cargo to rerun this script when the compiler variables change.
    for variable in ["TARGET", "CXX", "CXXFLAGS", "CRATE_CC_NO_DEFAULTS"] {
        (variable, env::var_os(variable)).hash(&mut hasher);
    }
    format!("{:016x}\n", hasher.finish())
}

/// A C++17 build with BehaviorTree.CPP's include paths and definitions.
fn common_build(source: &Path) -> cc::Build {
    let mut build = cc::Build::new();
    build
        .cpp(true)
        .std("c++17")
        .opt_level(1)
        .debug(false)
        .define("BTCPP_LIBRARY_VERSION", Some(format!("\"{VERSION}\"").as_str()))
        .define("NDEBUG", None)
        .include(source.join("include"))
        .include(source.join("3rdparty"))
        .include(source.join("3rdparty/minitrace"))
        .include(source.join("3rdparty/tinyxml2"))
        .include(source.join("3rdparty/minicoro"))
        .include(source.join("3rdparty/flatbuffers"));
    build
}

/// Unpack `archive` afresh into `out`, which gives the source tree `root`.
fn unpack(archive: &Path, out: &Path, root: &Path) {
    if root.exists() {
        fs::remove_dir_all(root).unwrap_or_else(|err| panic!("remove {}: {err}", root.display()));
    }
    let file = fs::File::open(archive).unwrap_or_else(|err| panic!("open {}: {err}", archive.display()));
    let mut tar = tar::Archive::new(flate2::read::GzDecoder::new(std::io::BufReader::new(file)));
    tar.unpack(out)
        .unwrap_or_else(|err| panic!("unpack {} into {}: {err}", archive.display(), out.display()));
    assert!(
        root.join("src/bt_factory.cpp").is_file(),
        "{} did not unpack to {} (another top-level folder?)",
        archive.display(),
        root.display()
    );
}

/// Every `.cpp` file under `dir`, recursively.
fn collect_sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let entries = fs::read_dir(dir).unwrap_or_else(|err| panic!("read {}: {err}", dir.display()));
    for entry in entries {
        let path = entry.unwrap_or_else(|err| panic!("read {}: {err}", dir.display())).path();
        if path.is_dir() {
            collect_sources(&path, out);
        } else if path.extension().is_some_and(|ext| ext == "cpp") {
            out.push(path);
        }
    }
}
