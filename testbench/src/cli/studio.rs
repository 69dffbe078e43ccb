//! `morpho studio`: the local web application (triangle editor, render, array view,
//! waves; the `studio` crate), with the RTL engines of this crate plugged in.

use super::CliError;
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::Arc;
use testbench::studio_engines::StudioEngines;

/// Start the studio: triangle editor, render, array view and waves in the browser.
///
/// A local web application with the source's triangle editor, the render kernel (model, and
/// RTL or lockstep for small sizes), MuLate's array view stepping the model, the RTL or both in lockstep cycle by cycle,
/// and waves from the model's VCD. Prints its URL; serves until Ctrl-C. The JSON API it uses
/// is documented in docs/studio.md.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho studio                       # http://127.0.0.1:PORT/, files in the current folder
  morpho studio --port 8080 --dir scenes")]
pub struct Args {
    /// TCP port (0: any free port)
    #[arg(long, default_value_t = 0)]
    port: u16,

    /// The only folder the studio reads and writes (load, save, images)
    #[arg(long, value_name = "DIR", default_value = ".")]
    dir: PathBuf,

    /// Address to listen on; anything but loopback exposes your files to the network
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1")]
    bind: IpAddr,
}

pub fn run(args: Args) -> Result<(), CliError> {
    if !args.bind.is_loopback() {
        eprintln!(
            "warning: --bind {}: the studio is reachable from other machines, with read and \
             write access to {}",
            args.bind,
            args.dir.display()
        );
    }
    let mut cfg = studio::Config::new(&args.dir);
    cfg.bind = args.bind;
    cfg.port = args.port;
    cfg.provider = Some(Arc::new(StudioEngines::cli()));
    let s = studio::Studio::start(cfg).map_err(CliError::input)?;
    println!("morpho studio: {}", s.url());
    println!("serving {} (Ctrl-C stops)", args.dir.display());
    s.wait();
    Ok(())
}
