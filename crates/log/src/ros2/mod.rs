//! ROS 2 bags: the robot log as real ROS 2 messages (DESIGN §8), CDR-encoded with
//! `ros2msg` schemas, so that `ros2 bag play`, `rosbags` and `mcap-ros2-support`
//! replay and decode it.

mod cdr;
pub(crate) mod decode;
mod msgs;
pub(crate) mod robot;
