//! `morpho studio`: a local web application over the project's own code — the source's
//! triangle editor (scene crate readers and writers), the render kernel on the model (and,
//! through an [`EngineProvider`] the CLI supplies, the RTL), MuLate's array view stepping
//! the model's machine (or, from the same provider, the RTL's, or both in lockstep), and
//! waves from the model's VCD writer. A tiny_http server with a
//! few worker threads answers the JSON API (docs/studio.md) and serves the page, whose
//! assets are embedded in the binary. It binds 127.0.0.1 unless told otherwise; every file
//! path is confined to `--dir`.

pub mod api;
pub mod array;
mod assets;
pub mod doc;
pub mod http;
pub mod jobs;
pub mod machine;
pub mod paths;
pub mod waves;

use kernels::engine::{EngineSetup, KernelEngine};
use kernels::KernelError;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::AtomicU64;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Builds the kernel engines the studio crate cannot (the RTL and the lockstep live in the
/// testbench crate, which depends on this one through the CLI).
pub trait EngineProvider: Send + Sync {
    fn build(
        &self,
        engine: kernels::Engine,
        setup: &EngineSetup,
    ) -> Result<Box<dyn KernelEngine>, KernelError>;

    /// The array view's machine of `engine` (rtl or lockstep) on `setup`, in reset.
    fn array(
        &self,
        engine: kernels::Engine,
        setup: &ArraySetup,
    ) -> Result<Box<dyn machine::ArrayMachine>, String> {
        let _ = setup;
        Err(format!("engine {engine:?}: no array view for it"))
    }
}

/// What an array run loads: a memory image on a machine configuration and, for the render
/// kernel, its first chunk's data (the words and their base address).
pub struct ArraySetup<'a> {
    pub image: &'a model::image::MemoryImage,
    pub cfg: &'a model::sim::Config,
    pub chunk: Option<(u32, &'a [u32])>,
}

/// How to start the studio.
pub struct Config {
    /// The only directory the API reads and writes.
    pub dir: PathBuf,
    pub bind: IpAddr,
    /// 0: any free port.
    pub port: u16,
    /// Worker threads answering requests.
    pub workers: usize,
    /// Largest request body and scene file read (bytes).
    pub max_upload: usize,
    pub provider: Option<Arc<dyn EngineProvider>>,
}

/// Largest upload by default: as large a scene file as the editor's triangle limit needs.
pub const MAX_UPLOAD: usize = 32 << 20;

impl Config {
    pub fn new(dir: impl Into<PathBuf>) -> Config {
        Config {
            dir: dir.into(),
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: 0,
            workers: 8,
            max_upload: MAX_UPLOAD,
            provider: None,
        }
    }
}

/// What the handlers share.
pub struct State {
    pub sandbox: paths::Sandbox,
    /// Scratch files (the scene rendered), outside `--dir`; removed with the studio.
    pub scratch: PathBuf,
    pub max_upload: usize,
    pub provider: Option<Arc<dyn EngineProvider>>,
    pub jobs: Mutex<Vec<Arc<jobs::Job>>>,
    pub array: array::Array,
    pub next_id: AtomicU64,
}

/// A running studio.
pub struct Studio {
    server: Arc<tiny_http::Server>,
    workers: Vec<JoinHandle<()>>,
    pub addr: SocketAddr,
    scratch: PathBuf,
}

impl Studio {
    /// Bind and start the workers.
    pub fn start(cfg: Config) -> Result<Studio, String> {
        let sandbox = paths::Sandbox::new(&cfg.dir)?;
        let server = tiny_http::Server::http(SocketAddr::new(cfg.bind, cfg.port))
            .map_err(|e| format!("cannot listen on {}:{}: {e}", cfg.bind, cfg.port))?;
        let addr = server
            .server_addr()
            .to_ip()
            .ok_or("the server is not on an IP socket")?;
        let scratch = std::env::temp_dir().join(format!(
            "morpho-studio-{}-{}",
            std::process::id(),
            addr.port()
        ));
        std::fs::create_dir_all(&scratch)
            .map_err(|e| format!("{}: cannot create: {e}", scratch.display()))?;
        let state = Arc::new(State {
            sandbox,
            scratch: scratch.clone(),
            max_upload: cfg.max_upload,
            provider: cfg.provider.clone(),
            jobs: Mutex::new(Vec::new()),
            array: array::Array::spawn(cfg.provider.clone()),
            next_id: AtomicU64::new(1),
        });
        let server = Arc::new(server);
        let max_body = cfg.max_upload + (1 << 20);
        let workers = (0..cfg.workers.max(1))
            .map(|_| {
                let (server, state) = (server.clone(), state.clone());
                std::thread::spawn(move || {
                    while let Ok(r) = server.recv() {
                        http::serve_one(r, max_body, &|req| api::handle(&state, req));
                    }
                })
            })
            .collect();
        Ok(Studio {
            server,
            workers,
            addr,
            scratch,
        })
    }

    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Serve until the process ends.
    pub fn wait(self) {
        for w in self.workers {
            let _ = w.join();
        }
    }

    /// Stop the workers and remove the scratch folder.
    pub fn stop(self) {
        for _ in &self.workers {
            self.server.unblock();
        }
        for w in self.workers {
            let _ = w.join();
        }
        let _ = std::fs::remove_dir_all(&self.scratch);
    }
}
