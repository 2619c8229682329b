//! Any bytes as a demonstration data set (`.npz`): reading never panics; a data set that reads
//! has consistent shapes (the training windows can be cut from it).
#![no_main]

use libfuzzer_sys::fuzz_target;
use swarmcast_io::dataset::DemoLog;

fuzz_target!(|data: &[u8]| {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("fuzz.npz");
    std::fs::write(&path, data).expect("write");
    if let Ok(log) = DemoLog::read(&path) {
        let (f, n, m) = (log.frames(), log.robots(), log.obstacles());
        assert_eq!(log.position.shape(), &[f, n, 3]);
        assert_eq!(log.obstacle_semi_axes.shape(), &[m, 3]);
        let _ = swarmcast_io::windows::windows(&log, 20, 20);
    }
});
