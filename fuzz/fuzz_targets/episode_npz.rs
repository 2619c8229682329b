//! `swarmcast export --rosbag2` on an arbitrary file as `episode.npz`: an error naming the file
//! (and the array), or a complete bag; never a panic, never a half-written bag.
#![no_main]

use libfuzzer_sys::fuzz_target;
use swarmcast_runtime::bebop::DriverSettings;
use swarmcast_runtime::export::export_episode;

fuzz_target!(|data: &[u8]| {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let episode = dir.path().join("episode.npz");
    std::fs::write(&episode, data).expect("written");
    let bag = dir.path().join("bag");
    match export_episode(&episode, &bag, Some(0), &DriverSettings::default()) {
        Ok(_) => assert!(bag.join("metadata.yaml").exists() && bag.join("bag_0.mcap").exists()),
        Err(e) => {
            assert!(e.to_string().contains("episode.npz") || e.to_string().contains("bag"), "{e}");
            let finished = bag.join("metadata.yaml").exists();
            assert!(!finished, "a bag that looks finished after an error");
        }
    }
});
