//! Which remote readers a participant's own writers have matched, read from
//! the participant's status events.
//!
//! A writer that is about to send a command must know that the node's
//! reader will get it. The graph's reader count (`Node::subscription_count`,
//! read off the discovery data) is not enough: it counts a reader as soon
//! as its discovery data arrives, and the writer adds the reader's proxy
//! only afterwards, in the participant's event loop. A VOLATILE writer
//! never sends a reader the samples written before it matched it (RustDDS
//! 0.15.1 `matched_reader_update` GAPs them), so a command sent in between
//! is lost: 4 of 50 trials lost theirs on a loaded machine (issue 20).
//!
//! RustDDS announces each match on the participant's status channel
//! (`DomainParticipantStatusEvent::RemoteReaderMatched`, sent once the
//! reader's proxy is in the writer). ros2-client keeps a writer's matched
//! count only through its `Spinner`, which neither the node nor
//! `boomsim publish` runs (it would put a second type on `/clock`: see "No
//! spinner" in [`super::dds`]); [`WriterMatches`] drains the channel
//! instead. The channel is one per participant: one `WriterMatches` per
//! participant, and nothing else may drain it.

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};

use ros2_client::dds::rustdds::{
    DomainParticipant, DomainParticipantStatusEvent, DomainParticipantStatusListener,
    StatusEvented, GUID,
};
use ros2_client::Context;

/// Each local writer → the remote readers it has matched (and not lost).
pub struct WriterMatches {
    status: DomainParticipantStatusListener,
    matched: RefCell<BTreeMap<GUID, BTreeSet<GUID>>>,
}

impl WriterMatches {
    /// The matches of `context`'s participant's writers, from the events
    /// still in its status channel on (RustDDS keeps 2,048).
    pub fn new(context: &Context) -> WriterMatches {
        WriterMatches {
            status: context.domain_participant().status_listener(),
            matched: RefCell::new(BTreeMap::new()),
        }
    }

    /// Takes in the status events that came since the last call: a match,
    /// a reader lost, a participant lost.
    fn take_events(&self) {
        let mut matched = self.matched.borrow_mut();
        while let Some(event) = self.status.try_recv_status() {
            match event {
                DomainParticipantStatusEvent::RemoteReaderMatched {
                    local_writer,
                    remote_reader,
                } => {
                    matched
                        .entry(local_writer)
                        .or_default()
                        .insert(remote_reader);
                }
                DomainParticipantStatusEvent::ReaderLost { guid, .. } => {
                    matched.values_mut().for_each(|r| {
                        r.remove(&guid);
                    });
                }
                DomainParticipantStatusEvent::ParticipantLost { id, .. } => {
                    matched
                        .values_mut()
                        .for_each(|r| r.retain(|g| g.prefix != id));
                }
                _ => {}
            }
        }
    }

    /// How many readers of other participants the local writer `writer`
    /// has matched: the readers its next sample goes to.
    pub fn remote_readers(&self, writer: GUID) -> usize {
        self.take_events();
        // (A GUID starts with its participant's prefix.)
        self.matched.borrow().get(&writer).map_or(0, |r| {
            r.iter().filter(|g| g.prefix != writer.prefix).count()
        })
    }

    /// Whether one of the local writers has matched a reader of another
    /// participant on the DDS topic `dds_topic` (e.g.
    /// `rq/boom/deploy_to/_action/send_goalRequest`): for the request
    /// writers of a service or action client, which the client does not
    /// show.
    pub fn any_remote_reader_on(&self, dp: &DomainParticipant, dds_topic: &str) -> bool {
        self.take_events();
        let readers: BTreeSet<GUID> = dp
            .discovered_readers()
            .iter()
            .filter(|r| r.subscription_topic_data.topic_name() == dds_topic)
            .map(|r| r.reader_proxy.remote_reader_guid)
            .collect();
        self.matched.borrow().iter().any(|(w, matched)| {
            matched
                .iter()
                .any(|r| r.prefix != w.prefix && readers.contains(r))
        })
    }

    /// Whether an action server of another participant is there for the
    /// goals of an action client of this one on `action` (e.g.
    /// `/boom/deploy_to`): its goal request reader matched by one of the
    /// local writers (a goal sent now reaches it) and its reply writer
    /// discovered. What `boomsim publish` and the DDS tests wait for before
    /// the first goal.
    pub fn action_server_matched(&self, dp: &DomainParticipant, action: &str) -> bool {
        let reply = action_dds_topic("rr", action, "send_goal", "Reply");
        self.any_remote_reader_on(dp, &action_request_topic(action, "send_goal"))
            && dp
                .discovered_writers()
                .iter()
                .any(|w| w.publication_topic_data.topic_name == reply)
    }
}

/// The DDS topic of the requests to the service `service` (`send_goal`,
/// `cancel_goal`, `get_result`) of the action `action` (e.g.
/// `/boom/deploy_to` gives `rq/boom/deploy_to/_action/send_goalRequest`).
pub fn action_request_topic(action: &str, service: &str) -> String {
    action_dds_topic("rq", action, service, "Request")
}

fn action_dds_topic(prefix: &str, action: &str, service: &str, suffix: &str) -> String {
    let base = action.trim_start_matches('/');
    format!("{prefix}/{base}/_action/{service}{suffix}")
}

#[cfg(test)]
mod tests {
    /// The names rmw gives an action's service topics (the DDS names
    /// rclpy's and rclcpp's action servers use, as the peers in
    /// tests/node_dds.rs see them).
    #[test]
    fn action_service_topics_are_named_as_rmw_names_them() {
        assert_eq!(
            super::action_request_topic("/boom/deploy_to", "send_goal"),
            "rq/boom/deploy_to/_action/send_goalRequest"
        );
        assert_eq!(
            super::action_dds_topic("rr", "/sat1/boom/deploy_to", "send_goal", "Reply"),
            "rr/sat1/boom/deploy_to/_action/send_goalReply"
        );
    }
}
