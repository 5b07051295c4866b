//! A topic's QoS as the project states it once ([`super::topics`]), and
//! its `offered_qos_profiles` channel metadata of rosbag2. The node turns
//! it into a ros2-client profile; the recorders write its YAML.
//!
//! rosbag2 stores, per topic, the QoS profiles the recorded publishers
//! offered, as a YAML list; `ros2 bag play` republishes with them. The
//! layout written here is the one current rosbag2 writes (bag format
//! version 9 and later): policies as rmw's strings (`keep_last`,
//! `reliable` / `best_effort`, `volatile` / `transient_local`, `automatic`),
//! durations as `{sec, nsec}` with zero meaning "unspecified". rosbag2 reads
//! `history` as a string or an integer but, from version 9 on,
//! reliability, durability and liveliness as strings only (older bags,
//! up to version 8, used the integer enum values).

/// Delivery guarantee.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    Reliable,
    BestEffort,
}

/// Whether late joiners get the last samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    Volatile,
    TransientLocal,
}

/// A publisher's QoS, as far as a recording stores it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    pub durability: Durability,
    /// Keep-last depth.
    pub depth: u32,
}

impl Qos {
    /// Reliable, volatile, keep last 10: the ROS 2 default for topics.
    pub const DEFAULT: Qos = Qos {
        reliability: Reliability::Reliable,
        durability: Durability::Volatile,
        depth: 10,
    };
    /// The YAML value of `offered_qos_profiles` for one publisher.
    pub fn offered_qos_profiles_yaml(&self) -> String {
        let reliability = match self.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        };
        let durability = match self.durability {
            Durability::TransientLocal => "transient_local",
            Durability::Volatile => "volatile",
        };
        let zero = "\n    sec: 0\n    nsec: 0";
        format!(
            "- history: keep_last\n  depth: {depth}\n  reliability: {reliability}\n  durability: {durability}\n  deadline:{zero}\n  lifespan:{zero}\n  liveliness: automatic\n  liveliness_lease_duration:{zero}\n  avoid_ros_namespace_conventions: false",
            depth = self.depth
        )
    }
}

impl Default for Qos {
    fn default() -> Self {
        Qos::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_is_a_one_element_list_with_rosbag2_keys() {
        let best_effort = Qos {
            reliability: Reliability::BestEffort,
            durability: Durability::Volatile,
            depth: 1,
        };
        let y = best_effort.offered_qos_profiles_yaml();
        assert!(
            y.starts_with(
                "- history: keep_last\n  depth: 1\n  reliability: best_effort\n  durability: volatile\n"
            ),
            "{y}"
        );
        for key in [
            "deadline:",
            "lifespan:",
            "liveliness: automatic",
            "liveliness_lease_duration:",
            "avoid_ros_namespace_conventions: false",
        ] {
            assert!(y.contains(key), "{key} in {y}");
        }
        assert_eq!(y.lines().filter(|l| l.starts_with('-')).count(), 1);
    }
}
