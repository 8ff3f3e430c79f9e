//! `headcal`: the robot bridge and the command-line jobs.

mod link;

fn main() {}
