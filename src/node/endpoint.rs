//! The errors of the node's DDS endpoints and the two helpers every
//! module that opens one uses ([`super::dds`], [`super::deploy_to`],
//! [`super::params`], [`super::services`], [`crate::publish::player`]): kept apart
//! so that those modules need not import each other.

use ros2_client::Name;

/// Why the DDS side could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum DdsError {
    #[error("cannot create the DDS participant on domain {domain_id}: {reason}")]
    Participant { domain_id: u16, reason: String },
    #[error("bad ROS name `{name}`: {reason}")]
    Name { name: String, reason: String },
    #[error("cannot create the ROS node `{name}`: {reason}")]
    Node { name: String, reason: String },
    #[error("cannot create the {what} for `{topic}`: {reason}")]
    Endpoint {
        what: &'static str,
        topic: String,
        reason: String,
    },
    #[error("cannot publish on `{topic}`: {reason}")]
    Publish { topic: String, reason: String },
}

/// `name` as a ROS name, or the error naming it.
pub(crate) fn topic_name(name: &str) -> Result<Name, DdsError> {
    Name::parse(name).map_err(|e| DdsError::Name {
        name: name.to_owned(),
        reason: e.to_string(),
    })
}

/// The error of a failed creation of the `what` (topic, publisher, ...)
/// for `topic`, for `map_err`.
pub(crate) fn endpoint(
    what: &'static str,
    topic: &str,
) -> impl FnOnce(ros2_client::CreateError) -> DdsError {
    let topic = topic.to_owned();
    move |e| DdsError::Endpoint {
        what,
        topic,
        reason: e.to_string(),
    }
}
