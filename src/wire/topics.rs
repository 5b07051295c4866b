//! The topics of a run, in one table: name, message type, QoS, how its
//! messages come about ([`Delivery`]: streamed with each published step,
//! latched once at the start, a command, the node's status) and when a
//! recording registers it ([`Registration`]: up front, or on the first
//! message written). A [`Topic`] names its row (its discriminant is the
//! row's index), so code says `Topic::State`, never a position;
//! [`TopicNames`] holds a run's name for each row, made once at the start.
//! The recorders (offline and the node's), the live view and the node's
//! DDS endpoints all read the table, so a topic has one QoS wherever it
//! appears: a recording declares (`offered_qos_profiles`) exactly what the
//! node offers on DDS. Adding a topic is a variant, a row and, for a
//! streamed one, its message in [`super::StepMessages`].
//!
//! The `~/deploy_to` goals and cancels, recorded as they were handed to
//! the core, are rows too ([`Topic::LengthGoal`], [`Topic::GoalCancel`]),
//! registered on first write: a recording has them only if a goal was
//! taken, and the live view and DDS have no endpoint for them (the action
//! is the node's DDS interface for goals, [`crate::node`]). They are named
//! beside the speed command topic ([`Naming::BesideSpeed`]:
//! `/sat1/boom/deploy_speed` gives `/sat1/boom/length_goal`), so a remap
//! of the speed topic moves them with it, and a reader given a command
//! topic finds them there ([`Topic::name_beside_speed`]).
//!
//! Every topic is reliable, volatile, keep-last 10: the ROS 2 default
//! (`rmw_qos_profile_default`) that `ros2 topic pub/echo`, rclcpp/rclpy,
//! RViz and Foxglove use unless told otherwise. A reliable writer also
//! matches best-effort readers (a `/clock` subscriber with rclcpp's
//! `ClockQoS`), so `/clock` needs no profile of its own.
//!
//! The one exception is `/tf_static`: reliable, transient-local, keep-last
//! 1, the QoS of `tf2_ros::StaticTransformBroadcaster` and of the
//! listeners of RViz, Foxglove and `tf2_ros` (a transient-local reader
//! does not match a volatile writer), so that a subscriber joining late
//! still gets the transform published once at the start.

use super::qos::Qos;

/// A topic of a run. The discriminant is the topic's row in [`TOPICS`]
/// (held there by a test): a topic is found by name, never by position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// `boomsim_msgs/msg/BoomState`: the full state of a step.
    State,
    /// `geometry_msgs/msg/PoseStamped`: the tip pose in `boom_base`.
    TipPose,
    /// `nav_msgs/msg/Path`: one pose per node, root first.
    Shape,
    /// `tf2_msgs/msg/TFMessage`: `boom_base` -> `boom_tip`.
    Tf,
    /// `rosgraph_msgs/msg/Clock`: the simulated time.
    Clock,
    /// `std_msgs/msg/Float64`: deployment speed commands \[m/s\].
    DeploySpeed,
    /// `std_msgs/msg/Float64`: hub rate commands \[rad/s\] (a turning base).
    BaseRate,
    /// `tf2_msgs/msg/TFMessage`: the parent frame -> the position frame,
    /// once at the start (see [`super::frames`]).
    TfStatic,
    /// `sensor_msgs/msg/JointState`: the prismatic joint `boom_deploy`.
    JointStates,
    /// `visualization_msgs/msg/MarkerArray`: beam, guide, tip and the
    /// strip's ribbon.
    Markers,
    /// `diagnostic_msgs/msg/DiagnosticArray`: the node's health, 1 Hz of
    /// wall time (the node only).
    Diagnostics,
    /// `boomsim_msgs/msg/LengthGoal`: a `~/deploy_to` goal as handed to
    /// the core (a recording only, on first write).
    LengthGoal,
    /// `boomsim_msgs/msg/GoalCancel`: a `~/deploy_to` cancel that braked
    /// the running goal (a recording only, on first write).
    GoalCancel,
}

/// How a topic's messages come about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// Streamed: one message per published step, from the step's snapshot
    /// ([`super::StepMessages`]).
    Step,
    /// Latched: once at the start, kept for subscribers that join later.
    Latched,
    /// A command coming in, recorded as it was handed to the core.
    Command,
    /// The node's own status, on wall-clock time (not a step's).
    Status,
}

/// When a recording registers a topic's channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Registration {
    /// Up front, before the first message of the run (the node's
    /// recording, `Recorder::add_topics`), or on first use offline; the
    /// live view advertises it from the start.
    UpFront,
    /// When its first message is written, and never before: a run that
    /// writes none has no such topic (the `~/deploy_to` goals and cancels
    /// of a run that took no goal), and the live view, which writes none,
    /// never advertises it.
    OnFirstWrite,
}

/// How a run names a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Naming {
    /// By its own row: the offline [`TopicSpec::name`], or the node's
    /// [`TopicSpec::node_name`] resolved against its namespace and remaps.
    Own,
    /// Beside the run's speed command topic ([`Topic::DeploySpeed`]): its
    /// parent and the last segment of [`TopicSpec::name`]
    /// (`/sat1/boom/deploy_speed` -> `/sat1/boom/length_goal`), so that it
    /// follows a remap of the speed topic.
    BesideSpeed,
}

/// One row of [`TOPICS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicSpec {
    pub topic: Topic,
    /// The name in an offline recording.
    pub name: &'static str,
    /// The name the node resolves against its namespace and remaps
    /// (`boom/...` relative, `/clock` and `/tf` absolute).
    pub node_name: &'static str,
    /// `pkg/msg/Type`.
    pub type_name: &'static str,
    pub qos: Qos,
    pub delivery: Delivery,
    pub registration: Registration,
    pub naming: Naming,
}

impl TopicSpec {
    /// The ROS package and the type within it (`pkg`, `Type` of
    /// `pkg/msg/Type`), the parts of a DDS type name.
    pub fn package_and_type(&self) -> (&'static str, &'static str) {
        let (package, rest) = self
            .type_name
            .split_once("/msg/")
            .expect("a table type name is pkg/msg/Type");
        (package, rest)
    }

    /// Whether `T` is this topic's message type (compared in parts: no
    /// name is formatted).
    pub fn carries<T: super::RosMessage>(&self) -> bool {
        self.package_and_type() == (T::PACKAGE, T::NAME)
    }

    /// The last segment of its name (`length_goal` of `/boom/length_goal`).
    fn last_segment(&self) -> &'static str {
        self.name
            .rsplit_once('/')
            .map_or(self.name, |(_, last)| last)
    }
}

const fn row(
    topic: Topic,
    names: (&'static str, &'static str),
    type_name: &'static str,
    delivery: Delivery,
) -> TopicSpec {
    TopicSpec {
        topic,
        name: names.0,
        node_name: names.1,
        type_name,
        qos: Qos::DEFAULT,
        delivery,
        registration: Registration::UpFront,
        naming: Naming::Own,
    }
}

/// A row of a `~/deploy_to` topic: a command recorded on first write,
/// beside the speed topic.
const fn goal_row(topic: Topic, name: &'static str, type_name: &'static str) -> TopicSpec {
    TopicSpec {
        registration: Registration::OnFirstWrite,
        naming: Naming::BesideSpeed,
        ..row(topic, (name, name), type_name, Command)
    }
}

/// The QoS of `/tf_static` (see the module docs).
pub const STATIC_QOS: Qos = Qos {
    reliability: super::qos::Reliability::Reliable,
    durability: super::qos::Durability::TransientLocal,
    depth: 1,
};

use Delivery::{Command, Latched, Status, Step};

/// Every topic, one row each, in the order of [`Topic`] (the order a
/// step's messages are written in). Adding a topic is a variant, a row
/// here and, for a step's topic, its message in [`super::StepMessages`].
pub const TOPICS: [TopicSpec; Topic::COUNT] = [
    row(
        Topic::State,
        ("/boom/state", "boom/state"),
        "boomsim_msgs/msg/BoomState",
        Step,
    ),
    row(
        Topic::TipPose,
        ("/boom/tip_pose", "boom/tip_pose"),
        "geometry_msgs/msg/PoseStamped",
        Step,
    ),
    row(
        Topic::Shape,
        ("/boom/shape", "boom/shape"),
        "nav_msgs/msg/Path",
        Step,
    ),
    row(Topic::Tf, ("/tf", "/tf"), "tf2_msgs/msg/TFMessage", Step),
    row(
        Topic::Clock,
        ("/clock", "/clock"),
        "rosgraph_msgs/msg/Clock",
        Step,
    ),
    row(
        Topic::DeploySpeed,
        ("/boom/deploy_speed", "boom/deploy_speed"),
        "std_msgs/msg/Float64",
        Command,
    ),
    row(
        Topic::BaseRate,
        ("/boom/base_rate", "boom/base_rate"),
        "std_msgs/msg/Float64",
        Command,
    ),
    TopicSpec {
        qos: STATIC_QOS,
        ..row(
            Topic::TfStatic,
            ("/tf_static", "/tf_static"),
            "tf2_msgs/msg/TFMessage",
            Latched,
        )
    },
    row(
        Topic::JointStates,
        ("/joint_states", "joint_states"),
        "sensor_msgs/msg/JointState",
        Step,
    ),
    row(
        Topic::Markers,
        ("/boom/markers", "boom/markers"),
        "visualization_msgs/msg/MarkerArray",
        Step,
    ),
    row(
        Topic::Diagnostics,
        ("/diagnostics", "/diagnostics"),
        "diagnostic_msgs/msg/DiagnosticArray",
        Status,
    ),
    goal_row(
        Topic::LengthGoal,
        "/boom/length_goal",
        "boomsim_msgs/msg/LengthGoal",
    ),
    goal_row(
        Topic::GoalCancel,
        "/boom/length_goal_cancel",
        "boomsim_msgs/msg/GoalCancel",
    ),
];

impl Topic {
    /// How many topics the table has.
    pub const COUNT: usize = 13;

    /// Every topic, in table order.
    pub const ALL: [Topic; Topic::COUNT] = [
        Topic::State,
        Topic::TipPose,
        Topic::Shape,
        Topic::Tf,
        Topic::Clock,
        Topic::DeploySpeed,
        Topic::BaseRate,
        Topic::TfStatic,
        Topic::JointStates,
        Topic::Markers,
        Topic::Diagnostics,
        Topic::LengthGoal,
        Topic::GoalCancel,
    ];

    /// Its row's index in [`TOPICS`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Its row of [`TOPICS`].
    pub const fn spec(self) -> &'static TopicSpec {
        &TOPICS[self as usize]
    }

    /// The name in a recording.
    pub const fn default_name(self) -> &'static str {
        self.spec().name
    }

    pub const fn qos(self) -> Qos {
        self.spec().qos
    }

    /// The topics whose messages come with each published step, in table
    /// order.
    pub fn streamed() -> impl Iterator<Item = Topic> {
        Topic::ALL
            .into_iter()
            .filter(|t| t.spec().delivery == Delivery::Step)
    }

    /// The topics a recording registers up front, and the live view
    /// advertises, in table order ([`Registration::UpFront`]).
    pub fn registered_up_front() -> impl Iterator<Item = Topic> {
        Topic::ALL
            .into_iter()
            .filter(|t| t.spec().registration == Registration::UpFront)
    }

    /// The row of the topic recorded under `name` by default, if any.
    pub fn by_default_name(name: &str) -> Option<&'static TopicSpec> {
        TOPICS.iter().find(|s| s.name == name)
    }

    /// This topic's name beside the speed command topic
    /// `deploy_speed_topic`: its parent and the last segment of this row's
    /// name (`/sat1/boom/deploy_speed` gives `/sat1/boom/length_goal` for
    /// [`Topic::LengthGoal`]), what [`Naming::BesideSpeed`] names a row
    /// (a reader given the command topic finds the goals there).
    pub fn name_beside_speed(self, deploy_speed_topic: &str) -> String {
        let last = self.spec().last_segment();
        match deploy_speed_topic.rsplit_once('/') {
            Some((parent, _)) => format!("{parent}/{last}"),
            None => last.to_owned(),
        }
    }
}

/// The topic a run's `~/deploy_to` goals are recorded on, beside its speed
/// command topic ([`Topic::LengthGoal`]'s row: `/boom/deploy_speed` ->
/// `/boom/length_goal`).
pub fn length_goal_topic(deploy_speed_topic: &str) -> String {
    Topic::LengthGoal.name_beside_speed(deploy_speed_topic)
}

/// The topic a run's `~/deploy_to` cancels are recorded on
/// ([`Topic::GoalCancel`]'s row: `/boom/deploy_speed` ->
/// `/boom/length_goal_cancel`).
pub fn goal_cancel_topic(deploy_speed_topic: &str) -> String {
    Topic::GoalCancel.name_beside_speed(deploy_speed_topic)
}

/// The QoS of a topic of a recording named `name`: its row's, or the ROS
/// default for a topic not in the table.
pub fn qos_of(name: &str) -> Qos {
    Topic::by_default_name(name).map_or(Qos::DEFAULT, |s| s.qos)
}

/// The names a run uses for its topics, one per row of [`TOPICS`]: the
/// table's by default, the node's after its namespace and remaps. Read
/// one with [`TopicNames::name`] or `names[topic]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicNames([String; Topic::COUNT]);

impl Default for TopicNames {
    /// The names of an offline recording.
    fn default() -> Self {
        TopicNames::from_table(|spec| spec.name.to_owned())
    }
}

impl TopicNames {
    /// The name of each topic made from its row by `name` (the node
    /// resolves [`TopicSpec::node_name`] against its namespace and
    /// remaps); a row named [`Naming::BesideSpeed`] is named beside the
    /// speed topic's name so made, not by `name`.
    pub fn from_table(mut name: impl FnMut(&TopicSpec) -> String) -> TopicNames {
        let own = Topic::ALL.map(|t| match t.spec().naming {
            Naming::Own => name(t.spec()),
            Naming::BesideSpeed => String::new(),
        });
        let speed = &own[Topic::DeploySpeed.index()];
        let names = Topic::ALL.map(|t| match t.spec().naming {
            Naming::Own => own[t.index()].clone(),
            Naming::BesideSpeed => t.name_beside_speed(speed),
        });
        TopicNames(names)
    }

    pub fn name(&self, topic: Topic) -> &str {
        &self.0[topic.index()]
    }

    /// The table topic named `name` here, if any.
    pub fn topic_named(&self, name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|&t| self.name(t) == name)
    }
}

impl std::ops::Index<Topic> for TopicNames {
    type Output = str;

    fn index(&self, topic: Topic) -> &str {
        self.name(topic)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{
        BoomState, Clock, DiagnosticArray, Float64, GoalCancel, JointState, LengthGoal,
        MarkerArray, NavPath, PoseStamped, RosMessage, TFMessage,
    };

    /// The message type of each topic, checked against the table.
    fn type_of(topic: Topic) -> String {
        match topic {
            Topic::State => BoomState::type_name(),
            Topic::TipPose => PoseStamped::type_name(),
            Topic::Shape => NavPath::type_name(),
            Topic::Tf | Topic::TfStatic => TFMessage::type_name(),
            Topic::JointStates => JointState::type_name(),
            Topic::Markers => MarkerArray::type_name(),
            Topic::Diagnostics => DiagnosticArray::type_name(),
            Topic::Clock => Clock::type_name(),
            Topic::DeploySpeed | Topic::BaseRate => Float64::type_name(),
            Topic::LengthGoal => LengthGoal::type_name(),
            Topic::GoalCancel => GoalCancel::type_name(),
        }
    }

    #[test]
    fn the_table_names_each_topic_once_with_its_message_type() {
        for (i, s) in TOPICS.iter().enumerate() {
            assert_eq!(s.type_name, type_of(s.topic), "{:?}", s.topic);
            assert_eq!(s.topic.index(), i, "{:?} is not in its row", s.topic);
            assert_eq!(Topic::ALL[i], s.topic);
            assert_eq!(s.topic.spec(), s);
            assert!(TOPICS[..i]
                .iter()
                .all(|o| o.topic != s.topic && o.name != s.name));
        }
    }

    /// The goal and cancel rows are named beside the speed topic: by
    /// default `/boom/length_goal` and `/boom/length_goal_cancel` (the
    /// names recordings have carried since goals were recorded), and after
    /// a remap of the speed topic beside the remapped name, whatever the
    /// node's closure would have named them.
    #[test]
    fn goal_topics_are_named_beside_the_speed_topic_and_follow_its_remap() {
        let names = TopicNames::default();
        assert_eq!(names[Topic::LengthGoal], *"/boom/length_goal");
        assert_eq!(names[Topic::GoalCancel], *"/boom/length_goal_cancel");
        let mut asked = Vec::new();
        let remapped = TopicNames::from_table(|spec| {
            asked.push(spec.topic);
            match spec.topic {
                Topic::DeploySpeed => "/sat1/cmd/speed".to_owned(),
                _ => format!("/sat1{}", spec.name),
            }
        });
        assert_eq!(remapped[Topic::LengthGoal], *"/sat1/cmd/length_goal");
        assert_eq!(remapped[Topic::GoalCancel], *"/sat1/cmd/length_goal_cancel");
        assert_eq!(remapped[Topic::BaseRate], *"/sat1/boom/base_rate");
        assert!(!asked.contains(&Topic::LengthGoal) && !asked.contains(&Topic::GoalCancel));
        // A relative speed topic with no parent.
        assert_eq!(Topic::LengthGoal.name_beside_speed("cmd"), "length_goal");
        assert_eq!(
            goal_cancel_topic("/a/b/deploy_speed"),
            "/a/b/length_goal_cancel"
        );
        assert_eq!(
            remapped.topic_named("/sat1/cmd/length_goal"),
            Some(Topic::LengthGoal)
        );
    }

    /// Only the goal and cancel rows wait for their first write; every
    /// other row is registered up front, and neither goal row is a step's.
    #[test]
    fn only_the_goal_rows_are_registered_on_first_write() {
        let on_first_write: Vec<Topic> = Topic::ALL
            .into_iter()
            .filter(|t| t.spec().registration == Registration::OnFirstWrite)
            .collect();
        assert_eq!(on_first_write, [Topic::LengthGoal, Topic::GoalCancel]);
        assert_eq!(Topic::registered_up_front().count(), Topic::COUNT - 2);
        assert!(Topic::streamed().all(|t| !on_first_write.contains(&t)));
        for t in &on_first_write {
            assert_eq!(t.spec().naming, Naming::BesideSpeed);
            assert_eq!(t.qos(), Qos::DEFAULT);
        }
    }
}
