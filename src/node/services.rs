//! The node's services: `~/reset` (`std_srvs/srv/Trigger`) and
//! `~/set_paused` (`std_srvs/srv/SetBool`), each served in both request
//! layouts (see [`super::dds`] on the two service mappings): the
//! rmw_fastrtps ("enhanced", request id in the inline QoS) and the
//! rmw_cyclonedds one (a 16-byte header in front of the body).
//!
//! # One request, two servers
//! Both servers read the same DDS topic, so each request reaches both. An
//! enhanced-layout request (a 1-byte body) is too short for the Cyclone
//! server's header and never decodes there. The reverse is not so: the
//! enhanced server reads the first byte of a Cyclone request's header as
//! the body, and for `SetBool` that byte (of the client's GUID) can be a
//! valid `bool` of either value. So an enhanced-layout request is acted on
//! only if no Cyclone-layout request arrived within [`SHADOW_WINDOW`]
//! before or after it: it is held for that long, then dropped as the
//! shadow of a Cyclone request or answered. The cost is that latency for
//! rmw_fastrtps clients; the risk left is a genuine rmw_fastrtps request
//! arriving within that window of a genuine rmw_cyclonedds one (two
//! clients of different middlewares calling the node at once), whose
//! answer would then be lost (the client times out; nothing is applied
//! twice or wrongly).
//!
//! # When requests take effect
//! The node applies them at its next step boundary, in arrival order,
//! like commands: a reset returns the boom to its initial state with the
//! clock going on (`Simulation::restart_keeping_clock`); a pause holds the
//! clock (no steps, the state and `/clock` republished once a second) until
//! `set_paused(false)`. A reply says what was done (`success` false only
//! for a request that cannot be honoured, e.g. pausing a paused node is
//! fine and says so).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use ros2_client::{Node, RmwRequestId, Server, ServiceMapping, ServiceTypeName};
use serde::{Deserialize, Serialize};

use super::endpoint::{server, DdsError};

/// How long an enhanced-layout request is held to tell it from the shadow
/// of a Cyclone-layout one (module docs).
pub const SHADOW_WINDOW: Duration = Duration::from_millis(150);

/// `std_srvs/srv/Trigger` request: empty, so one placeholder byte on the
/// wire (what rosidl generates for an empty structure).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}

/// `std_srvs/srv/Trigger` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}

/// `std_srvs/srv/SetBool` request.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SetBoolRequest {
    pub data: bool,
}

/// `std_srvs/srv/SetBool` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SetBoolResponse {
    pub success: bool,
    pub message: String,
}

impl ros2_client::Message for TriggerRequest {}
impl ros2_client::Message for TriggerResponse {}
impl ros2_client::Message for SetBoolRequest {}
impl ros2_client::Message for SetBoolResponse {}

/// A request for the node's loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServiceRequest {
    Reset,
    SetPaused(bool),
}

/// Which server a request came through (its reply goes back the same way).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Layout {
    Enhanced,
    Cyclone,
}

/// A request taken from DDS, waiting for the loop (and, if enhanced, for
/// its shadow window to pass).
#[derive(Debug, Clone, Copy)]
struct Pending<T> {
    item: T,
    layout: Layout,
    arrived: Instant,
}

/// The rule of the module docs, apart from DDS: enhanced-layout requests
/// wait [`SHADOW_WINDOW`] and are dropped if a Cyclone-layout one arrives
/// within that window before or after them.
#[derive(Debug)]
pub(super) struct ShadowQueue<T> {
    pending: VecDeque<Pending<T>>,
    last_cyclone: Option<Instant>,
}

impl<T> ShadowQueue<T> {
    pub(super) fn new() -> Self {
        ShadowQueue {
            pending: VecDeque::new(),
            last_cyclone: None,
        }
    }

    pub(super) fn take(&mut self, item: T, layout: Layout, now: Instant) {
        if layout == Layout::Cyclone {
            self.last_cyclone = Some(now);
            // Enhanced ones taken just before are its shadow.
            self.pending.retain(|p| {
                p.layout == Layout::Cyclone
                    || now.saturating_duration_since(p.arrived) > SHADOW_WINDOW
            });
        } else if self
            .last_cyclone
            .is_some_and(|t| now.saturating_duration_since(t) <= SHADOW_WINDOW)
        {
            return;
        }
        self.pending.push_back(Pending {
            item,
            layout,
            arrived: now,
        });
    }

    /// The items to act on now, in arrival order (an enhanced one blocks
    /// those behind it until its window has passed).
    pub(super) fn due(&mut self, now: Instant) -> Vec<(T, Layout)> {
        let mut out = Vec::new();
        while let Some(p) = self.pending.front() {
            if p.layout == Layout::Enhanced
                && now.saturating_duration_since(p.arrived) < SHADOW_WINDOW
            {
                break;
            }
            let p = self.pending.pop_front().expect("a front element");
            out.push((p.item, p.layout));
        }
        out
    }
}

/// The four servers and the requests taken but not yet answered.
pub struct NodeServices {
    reset: [Server<TriggerRequest, TriggerResponse>; 2],
    set_paused: [Server<SetBoolRequest, SetBoolResponse>; 2],
    queue: ShadowQueue<(ServiceRequest, RmwRequestId)>,
}

pub(super) const LAYOUTS: [Layout; 2] = [Layout::Enhanced, Layout::Cyclone];

/// The ros2-client mapping of a layout.
pub(super) fn mapping(layout: Layout) -> ServiceMapping {
    match layout {
        Layout::Enhanced => ServiceMapping::Enhanced,
        Layout::Cyclone => ServiceMapping::Cyclone,
    }
}

// (Where the action server and the player take the services' QoS.)
pub(crate) use super::endpoint::service_qos;

impl NodeServices {
    /// `FQ_NAME/reset` and `FQ_NAME/set_paused` in both layouts.
    pub fn open(node: &mut Node, fq_name: &str) -> Result<NodeServices, DdsError> {
        let (reset_name, paused) = (format!("{fq_name}/reset"), format!("{fq_name}/set_paused"));
        let trigger = ServiceTypeName::new("std_srvs", "Trigger");
        let set_bool = ServiceTypeName::new("std_srvs", "SetBool");
        let mut reset = Vec::new();
        let mut set_paused = Vec::new();
        for layout in LAYOUTS {
            let m = mapping(layout);
            reset.push(server(node, m, &reset_name, &trigger, "reset service")?);
            set_paused.push(server(node, m, &paused, &set_bool, "set_paused service")?);
        }
        Ok(NodeServices {
            reset: two(reset),
            set_paused: two(set_paused),
            queue: ShadowQueue::new(),
        })
    }

    /// Takes the requests that arrived since the last call (not yet acted
    /// on: see [`NodeServices::due`]).
    pub fn poll(&mut self, now: Instant) {
        for (i, layout) in LAYOUTS.into_iter().enumerate() {
            while let Ok(Some((id, _))) = self.reset[i].receive_request() {
                self.take(ServiceRequest::Reset, id, layout, now);
            }
            while let Ok(Some((id, req))) = self.set_paused[i].receive_request() {
                self.take(ServiceRequest::SetPaused(req.data), id, layout, now);
            }
        }
    }

    fn take(&mut self, request: ServiceRequest, id: RmwRequestId, layout: Layout, now: Instant) {
        self.queue.take((request, id), layout, now);
    }

    /// The requests to act on now, in arrival order; answer each with
    /// [`NodeServices::answer`].
    pub fn due(&mut self, now: Instant) -> Vec<(ServiceRequest, ReplyTo)> {
        self.queue
            .due(now)
            .into_iter()
            .map(|((request, id), layout)| (request, ReplyTo { id, layout }))
            .collect()
    }

    /// Sends the reply to a request taken from [`NodeServices::due`].
    pub fn answer(&self, request: ServiceRequest, to: ReplyTo, success: bool, message: String) {
        let i = LAYOUTS
            .iter()
            .position(|l| *l == to.layout)
            .expect("a layout of the list");
        // A client that left cannot be answered; nothing to do about it.
        let _ = match request {
            ServiceRequest::Reset => self.reset[i]
                .send_response(to.id, TriggerResponse { success, message })
                .map_err(|_| ()),
            ServiceRequest::SetPaused(_) => self.set_paused[i]
                .send_response(to.id, SetBoolResponse { success, message })
                .map_err(|_| ()),
        };
    }
}

/// The two servers of a service, enhanced first.
pub(super) fn two<T>(v: Vec<T>) -> [T; 2] {
    v.try_into()
        .unwrap_or_else(|_| unreachable!("one server per layout"))
}

/// Where the reply to a request goes.
#[derive(Debug, Clone, Copy)]
pub struct ReplyTo {
    id: RmwRequestId,
    layout: Layout,
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    /// An rmw_fastrtps request alone is acted on once its window has passed.
    #[test]
    fn an_enhanced_request_waits_its_window() {
        let t0 = Instant::now();
        let mut q = ShadowQueue::new();
        q.take(1, Layout::Enhanced, t0);
        assert!(q.due(t0 + 100 * MS).is_empty());
        assert_eq!(q.due(t0 + 151 * MS), [(1, Layout::Enhanced)]);
    }

    /// A Cyclone request's shadow in the enhanced server, before or after
    /// it within the window, is dropped; the Cyclone one is due at once.
    #[test]
    fn the_shadow_of_a_cyclone_request_is_dropped_either_way() {
        let t0 = Instant::now();
        // (first, second, when the second comes [ms], the Cyclone one)
        for (first, second, later, cyclone) in [
            ((1, Layout::Cyclone), (2, Layout::Enhanced), 5, 1),
            ((3, Layout::Enhanced), (4, Layout::Cyclone), 10, 4),
        ] {
            let mut q = ShadowQueue::new();
            q.take(first.0, first.1, t0);
            q.take(second.0, second.1, t0 + later * MS);
            assert_eq!(q.due(t0 + later * MS), [(cyclone, Layout::Cyclone)]);
            assert!(q.due(t0 + 500 * MS).is_empty());
        }
    }

    /// Requests of the two layouts well apart are all answered, in order.
    #[test]
    fn requests_apart_are_all_answered_in_order() {
        let t0 = Instant::now();
        let mut q = ShadowQueue::new();
        q.take(1, Layout::Enhanced, t0);
        q.take(2, Layout::Cyclone, t0 + 400 * MS);
        q.take(3, Layout::Enhanced, t0 + 800 * MS);
        assert_eq!(
            q.due(t0 + 400 * MS),
            [(1, Layout::Enhanced), (2, Layout::Cyclone)]
        );
        assert!(q.due(t0 + 900 * MS).is_empty());
        assert_eq!(q.due(t0 + 951 * MS), [(3, Layout::Enhanced)]);
    }
}
