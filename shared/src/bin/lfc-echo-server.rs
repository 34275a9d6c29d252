//! Test helper: serves `lfc_shared::testkit::EchoHandler` on a service of a run.
//!
//! ```text
//! lfc-echo-server --run RUN [--service NAME] [--parent-watch]
//! lfc-echo-server --intermediate [--no-pdeathsig] --run RUN ...   # spawns a server child, then idles
//! lfc-echo-server --client-loop --run RUN [--service NAME]          # a client sending HELLO forever
//! ```
//!
//! Exit codes: 0 after SHUTDOWN or a stop, 3 when the client died, 2 on usage errors, 1 on
//! other errors.

use std::time::Duration;

use lfc_shared::testkit::EchoHandler;
use lfc_shared::RunId;
use lfc_shared::{ChildProcess, ParentWatch};
use lfc_shared::{Client, Server, StopReason};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut run = None;
    let mut service = "echo".to_string();
    let mut parent_watch = false;
    let mut intermediate = false;
    let mut pdeathsig = true;
    let mut client_loop = false;
    let mut rest = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--run" => {
                run = it.next().cloned();
                rest.push(a.clone());
                rest.extend(run.clone());
            }
            "--service" => {
                if let Some(s) = it.next() {
                    service = s.clone();
                    rest.push(a.clone());
                    rest.push(s.clone());
                }
            }
            "--parent-watch" => {
                parent_watch = true;
                rest.push(a.clone());
            }
            "--intermediate" => intermediate = true,
            "--no-pdeathsig" => pdeathsig = false,
            "--client-loop" => client_loop = true,
            other => {
                eprintln!("lfc-echo-server: unknown argument {other:?}");
                std::process::exit(2);
            }
        }
    }
    let Some(run) = run.and_then(|r| RunId::new(&r).ok()) else {
        eprintln!("lfc-echo-server: --run RUN (a valid run id) is required");
        std::process::exit(2);
    };

    if client_loop {
        let mut client = match Client::connect(&run, &service, Duration::from_secs(10)) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("lfc-echo-server: {e}");
                std::process::exit(1);
            }
        };
        loop {
            if let Err(e) = client.hello(Duration::from_secs(10)) {
                eprintln!("lfc-echo-server: {e}");
                std::process::exit(1);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    if intermediate {
        let exe = match std::env::current_exe() {
            Ok(e) => e,
            Err(e) => {
                eprintln!("lfc-echo-server: {e}");
                std::process::exit(1);
            }
        };
        let mut cmd = std::process::Command::new(exe);
        cmd.args(&rest).stdin(std::process::Stdio::null());
        let _child = match ChildProcess::spawn_command("echo-server", cmd, pdeathsig) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("lfc-echo-server: {e}");
                std::process::exit(1);
            }
        };
        // Idle until killed; the test kills this process to orphan the server.
        loop {
            std::thread::sleep(Duration::from_secs(1));
        }
    }

    let watch = ParentWatch::new();
    let mut server = match Server::create(&run, &service) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("lfc-echo-server: {e}");
            std::process::exit(1);
        }
    };
    let mut handler = EchoHandler::default();
    let mut should_stop = || parent_watch && watch.gone();
    match server.serve(&mut handler, &mut should_stop) {
        Ok(StopReason::ClientDied) => std::process::exit(3),
        Ok(_) => {}
        Err(e) => {
            eprintln!("lfc-echo-server: {e}");
            std::process::exit(1);
        }
    }
}
