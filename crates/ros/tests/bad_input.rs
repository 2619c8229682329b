//! The bad-input suite of the robot-bus commands: each malformed input is refused with exit
//! code 2 and one line naming the flag or file, before any process starts, and leaves no
//! output behind (the harness is the `swarmcast` binary's, `crates/cli/tests/common/suite.rs`).

use std::path::Path;

#[path = "../../cli/tests/common/suite.rs"]
mod suite;
use suite::case;

#[test]
fn every_malformed_input_exits_2_with_a_named_one_line_error_and_no_output() {
    let exe = Path::new(env!("CARGO_BIN_EXE_swarmcast-ros"));
    let cases = vec![
        // The robot runtime: `launch` checks its robots' flags before it starts a process.
        case(
            "launch with the centralized planner",
            "launch --scenario symmetric-swap --planner centralized --lockstep --out out",
            &["--planner", "centralized"],
        ),
        case(
            "launch with the shared-plans planner",
            "launch --scenario symmetric-swap --planner shared-plans --lockstep --out out",
            &["--planner", "shared-plans"],
        ),
        case(
            "launch with a missing model",
            "launch --scenario symmetric-swap --model nowhere --lockstep --out out",
            &["--model", "nowhere"],
        ),
        case(
            "launch with a tilt setting of 0",
            "launch --scenario symmetric-swap --max-tilt-deg 0 --lockstep --out out",
            &["--max-tilt-deg"],
        ),
        case(
            "launch --restart-after without --kill",
            "launch --scenario symmetric-swap --restart-after 1 --lockstep --out out",
            &["--restart-after", "--kill"],
        ),
        case(
            "launch --timeout 0",
            "launch --scenario symmetric-swap --timeout 0 --lockstep --out out",
            &["--timeout"],
        ),
        case(
            "arena --startup-timeout NaN",
            "arena --scenario symmetric-swap --startup-timeout NaN --lockstep --out out",
            &["--startup-timeout"],
        ),
        case(
            "arena --command-hold 0",
            "arena --scenario symmetric-swap --command-hold 0 --out out",
            &["--command-hold"],
        ),
        case(
            "export of a missing episode",
            "export --episode missing.npz --rosbag2 bag",
            &["missing.npz"],
        ),
        case(
            "export of a file that is not an episode",
            "export --episode notes.npz --rosbag2 bag",
            &["notes.npz"],
        )
        .file("notes.npz", "not a zip archive"),
        case(
            "export into a folder of other files",
            "export --episode e.npz --rosbag2 bag",
            &["bag", "not empty"],
        )
        .file("bag/mine.txt", "mine")
        .file("e.npz", "PK"),
        case(
            "robot --idle-timeout NaN (it would never expire)",
            "robot --scenario symmetric-swap --index 0 --idle-timeout NaN --lockstep",
            &["--idle-timeout"],
        ),
    ];
    let failures = suite::failures(exe, cases);
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}
