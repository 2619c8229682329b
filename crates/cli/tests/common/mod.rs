//! Fixtures shared by the binary's test files.

/// Two robots swapping sides 2 m apart at 1.2 m height: the smallest scenario file.
pub const PAIR: &str = r#"
name = "pair"
time_limit_s = 12.0
[[robots]]
start_m = [-2.0, 0.0, 1.2]
goal_m = [2.0, 0.0, 1.2]
[[robots]]
start_m = [-2.0, 2.0, 1.2]
goal_m = [2.0, 2.0, 1.2]
"#;
