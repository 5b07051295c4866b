//! The errors of the node's DDS endpoints and the helpers every module
//! that opens one uses ([`super::dds`], [`super::deploy_to`],
//! [`super::params`], [`super::services`], [`crate::publish::player`]):
//! names, errors, the services' QoS and a server on it. Kept apart so that
//! those modules need not import each other.

use ros2_client::{
    qos::{History, QosProfile, Reliability, WhenFull},
    Message, Name, Node, Server, ServiceMapping, ServiceTypeName,
};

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

/// The QoS of the node's services (rmw's services default: reliable,
/// volatile, keep last 10).
pub(crate) fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
        .history(History::KeepLast { depth: 10 })
}

/// A server of the service type `ty` on `name` in the request layout of
/// `mapping`, with [`service_qos`]; `what` names it in the error.
pub(crate) fn server<Req, Resp>(
    node: &mut Node,
    mapping: ServiceMapping,
    name: &str,
    ty: &ServiceTypeName,
    what: &'static str,
) -> Result<Server<Req, Resp>, DdsError>
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let qos = service_qos();
    node.create_server(mapping, &topic_name(name)?, ty, qos.clone(), qos)
        .map_err(endpoint(what, name))
}
