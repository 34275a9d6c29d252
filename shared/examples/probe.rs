use iceoryx2::prelude::*;
use lfc_shared::naming::*;
use lfc_shared::protocol::*;
fn main() {
    let run = RunId::new("probe1").unwrap();
    let cfg = run.config();
    {
        let node = NodeBuilder::new().config(&cfg).signal_handling_mode(SignalHandlingMode::Disabled).create::<ipc::Service>().unwrap();
        let svc = node.service_builder(&iox_service_name(&service_name(&run, "planner").unwrap()).unwrap())
            .request_response::<[u64],[u64]>()
            .request_user_header::<RequestHeader>()
            .response_user_header::<ResponseHeader>()
            .create().unwrap();
        let ev = node.service_builder(&iox_service_name(&request_event_name(&run, "planner").unwrap()).unwrap()).event().create().unwrap();
        let _l = ev.listener_builder().create().unwrap();
        let server = svc.server_builder().initial_max_slice_len(1024).allocation_strategy(AllocationStrategy::PowerOfTwo).create().unwrap();
        let client = svc.client_builder().initial_max_slice_len(1024).allocation_strategy(AllocationStrategy::PowerOfTwo).create().unwrap();
        let _ = (&server, &client);
        for f in run_files(&run) { println!("live: {}", f.display()); }
        let out = std::process::Command::new("sh").arg("-c").arg("du -sh /dev/shm; ls -la /dev/shm | head; find /tmp/iceoryx2 | head -40").output().unwrap();
        println!("{}", String::from_utf8_lossy(&out.stdout));
    }
    for f in run_files(&run) { println!("after: {}", f.display()); }
    println!("removed {:?}", cleanup_run(&run));
    for f in run_files(&run) { println!("left: {}", f.display()); }
}
