// A Fast DDS action client for the boomsim node's ~/deploy_to, as
// rmw_fastrtps_cpp would be one: the action's services in the rmw_fastrtps
// ("enhanced") layout, the request id in the inline QoS (PID_RELATED_SAMPLE_
// IDENTITY carrying the reply reader's GUID), the reply matched by the
// related sample identity the server sends back; the exact ROS 2 DDS topic
// and type names. Payloads are CDR written and read by hand here (an
// independent encoding of msg/action/DeployTo.action), through a raw-bytes
// TopicDataType, since no generated type support for boomsim_msgs exists.
//
//   peer NODE_NAME TARGET_LENGTH MAX_SPEED MAX_LENGTH
//   peer NODE_NAME TARGET_LENGTH MAX_SPEED MAX_LENGTH --until-the-node-stops
//
// Sends a goal to TARGET_LENGTH, asks for its result, and checks: accepted,
// SUCCEEDED, reached, final_length == TARGET_LENGTH exactly, feedback
// arriving and never past the target; then a goal beyond MAX_LENGTH is
// rejected. With --until-the-node-stops it sends the goal, asks for its
// result and expects the node (stopped meanwhile by the caller) to end it
// ABORTED, "the node stopped (a signal)", before it leaves. Exit status 0 on success, 1 with a message otherwise. Run only
// inside the loopback-only namespace of tests/dds_peers.sh.
//
// Built against the Fast DDS 2.14 of the ros-jazzy-* wheels (ros-fastrtps).

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/common/WriteParams.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <vector>

using namespace eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using eprosima::fastrtps::rtps::WriteParams;
using Bytes = std::vector<uint8_t>;

namespace {

[[noreturn]] void fail(const std::string& msg) {
    std::fprintf(stderr, "fastdds_action: FAIL: %s\n", msg.c_str());
    std::exit(1);
}

void check(bool ok, const std::string& msg) {
    if (!ok) fail(msg);
}

// A type whose sample is its serialized payload (encapsulation included).
class RawType : public TopicDataType {
public:
    explicit RawType(const std::string& name) {
        setName(name.c_str());
        m_typeSize = 1 << 16;
        m_isGetKeyDefined = false;
    }
    bool serialize(void* data, SerializedPayload_t* payload) override {
        auto* b = static_cast<Bytes*>(data);
        if (b->size() > payload->max_size) return false;
        std::memcpy(payload->data, b->data(), b->size());
        payload->length = static_cast<uint32_t>(b->size());
        return true;
    }
    bool deserialize(SerializedPayload_t* payload, void* data) override {
        auto* b = static_cast<Bytes*>(data);
        b->assign(payload->data, payload->data + payload->length);
        return true;
    }
    std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
        return [data]() { return static_cast<uint32_t>(static_cast<Bytes*>(data)->size()); };
    }
    void* createData() override { return new Bytes(); }
    void deleteData(void* data) override { delete static_cast<Bytes*>(data); }
    bool getKey(void*, InstanceHandle_t*, bool) override { return false; }
};

// CDR little endian, alignment counted from the body (after the 4-byte
// encapsulation header).
struct Writer {
    Bytes b{0x00, 0x01, 0x00, 0x00};
    void align(size_t n) {
        while ((b.size() - 4) % n) b.push_back(0);
    }
    void bytes(const uint8_t* p, size_t n) { b.insert(b.end(), p, p + n); }
    void f64(double v) {
        align(8);
        bytes(reinterpret_cast<const uint8_t*>(&v), 8);
    }
};

struct Reader {
    const Bytes& b;
    size_t at = 4;
    void align(size_t n) {
        while ((at - 4) % n) at++;
    }
    void need(size_t n) {
        if (at + n > b.size()) fail("a reply shorter than its type");
    }
    uint8_t u8() {
        need(1);
        return b[at++];
    }
    int32_t i32() {
        align(4);
        need(4);
        int32_t v;
        std::memcpy(&v, &b[at], 4);
        at += 4;
        return v;
    }
    uint32_t u32() { return static_cast<uint32_t>(i32()); }
    double f64() {
        align(8);
        need(8);
        double v;
        std::memcpy(&v, &b[at], 8);
        at += 8;
        return v;
    }
    std::string str() {
        uint32_t n = u32();
        need(n);
        std::string s(reinterpret_cast<const char*>(&b[at]), n ? n - 1 : 0);
        at += n;
        return s;
    }
};

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

DataWriterQos service_writer_qos() {
    DataWriterQos q = DATAWRITER_QOS_DEFAULT;
    q.reliability().kind = RELIABLE_RELIABILITY_QOS;
    q.durability().kind = VOLATILE_DURABILITY_QOS;
    q.history().kind = KEEP_LAST_HISTORY_QOS;
    q.history().depth = 10;
    return q;
}

DataReaderQos reader_qos(int depth) {
    DataReaderQos q = DATAREADER_QOS_DEFAULT;
    q.reliability().kind = RELIABLE_RELIABILITY_QOS;
    q.durability().kind = VOLATILE_DURABILITY_QOS;
    q.history().kind = KEEP_LAST_HISTORY_QOS;
    q.history().depth = depth;
    return q;
}

struct Peer {
    DomainParticipant* dp;
    Publisher* pub;
    Subscriber* sub;

    Topic* topic(const std::string& name, const std::string& type) {
        TypeSupport ts(new RawType(type));
        check(ts.register_type(dp) == ReturnCode_t::RETCODE_OK, "cannot register " + type);
        Topic* t = dp->create_topic(name, type, TOPIC_QOS_DEFAULT);
        check(t != nullptr, "cannot create topic " + name);
        return t;
    }
};

// One service of the action in the rmw_fastrtps layout.
struct Service {
    std::string name;
    DataWriter* rq;
    DataReader* rr;

    Service(Peer& p, const std::string& base, const std::string& srv, const std::string& type)
        : name(srv) {
        rq = p.pub->create_datawriter(
            p.topic("rq" + base + "/_action/" + srv + "Request", type + "_Request_"),
            service_writer_qos());
        rr = p.sub->create_datareader(
            p.topic("rr" + base + "/_action/" + srv + "Reply", type + "_Response_"), reader_qos(10));
        check(rq && rr, "cannot create the endpoints of " + srv);
    }

    bool matched() {
        PublicationMatchedStatus ps;
        SubscriptionMatchedStatus ss;
        rq->get_publication_matched_status(ps);
        rr->get_subscription_matched_status(ss);
        return ps.current_count > 0 && ss.current_count > 0;
    }

    // Sends the request, returns the reply whose related sample identity
    // names it (as rmw_fastrtps_cpp's client does).
    Bytes call(Bytes request, double timeout) {
        WriteParams wp;
        // The reply reader's GUID rides along, as rmw_fastrtps sets it.
        wp.related_sample_identity().writer_guid() = rr->guid();
        check(rq->write(&request, wp), "cannot write a " + name + " request");
        auto sent = wp.sample_identity();
        auto t0 = Clock::now();
        while (since(t0) < timeout) {
            Bytes reply;
            SampleInfo info;
            while (rr->take_next_sample(&reply, &info) == ReturnCode_t::RETCODE_OK) {
                if (info.valid_data &&
                    info.related_sample_identity.sequence_number() == sent.sequence_number()) {
                    return reply;
                }
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        fail("no reply to " + name + " within " + std::to_string(timeout) + " s");
    }
};

struct Goal {
    uint8_t id[16];
};

}  // namespace

int main(int argc, char** argv) {
    check(argc == 5 || argc == 6,
          "usage: peer NODE_NAME TARGET_LENGTH MAX_SPEED MAX_LENGTH [--until-the-node-stops]");
    const bool until_stop = argc == 6 && std::string(argv[5]) == "--until-the-node-stops";
    const std::string node = argv[1];
    const double target = std::atof(argv[2]), max_speed = std::atof(argv[3]),
                 max_length = std::atof(argv[4]);
    const char* dom = std::getenv("ROS_DOMAIN_ID");
    Peer p;
    p.dp = DomainParticipantFactory::get_instance()->create_participant(
        dom ? std::atoi(dom) : 0, PARTICIPANT_QOS_DEFAULT);
    check(p.dp != nullptr, "cannot create a participant");
    p.pub = p.dp->create_publisher(PUBLISHER_QOS_DEFAULT);
    p.sub = p.dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
    const std::string base = "/" + node + "/deploy_to";
    const std::string types = "boomsim_msgs::action::dds_::DeployTo";
    Service send_goal(p, base, "send_goal", types + "_SendGoal");
    Service get_result(p, base, "get_result", types + "_GetResult");
    DataReader* feedback = p.sub->create_datareader(
        p.topic("rt" + base + "/_action/feedback", types + "_FeedbackMessage_"), reader_qos(5000));
    check(feedback != nullptr, "cannot create the feedback reader");

    auto t0 = Clock::now();
    while (!(send_goal.matched() && get_result.matched())) {
        check(since(t0) < 20, "the action's services were not discovered");
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    // (Matched here is not yet matched on the node's side.)
    std::this_thread::sleep_for(std::chrono::seconds(1));

    std::mt19937_64 rng(std::random_device{}());
    auto new_goal = [&]() {
        Goal g;
        for (auto& x : g.id) x = static_cast<uint8_t>(rng());
        return g;
    };
    auto goal_request = [&](const Goal& g, double length, double speed) {
        Writer w;
        w.bytes(g.id, 16);
        w.f64(length);
        w.f64(speed);
        return w.b;
    };

    // A goal to the target.
    Goal g = new_goal();
    Bytes reply = send_goal.call(goal_request(g, target, max_speed), 10);
    Reader r{reply};
    bool accepted = r.u8() != 0;
    int32_t sec = r.i32();
    uint32_t nsec = r.u32();
    check(accepted, "the goal to " + std::to_string(target) + " m was not accepted");
    std::printf("fastdds_action: goal accepted at t = %d.%09u s\n", sec, nsec);

    Writer rq;
    rq.bytes(g.id, 16);
    if (until_stop) std::printf("fastdds_action: waiting for the node to stop\n");
    std::fflush(stdout);
    Bytes res = get_result.call(rq.b, 60);
    Reader rr{res};
    int status = static_cast<int8_t>(rr.u8());
    double final_length = rr.f64();
    bool reached = rr.u8() != 0;
    std::string reason = rr.str();
    if (until_stop) {
        check(status == 6 && !reached && reason == "the node stopped (a signal)",
              "a goal running at the node's end: status " + std::to_string(status) + ", " + reason);
        std::printf("fastdds_action: the node's end aborted the goal at %.6f m (%s); OK\n",
                    final_length, reason.c_str());
        return 0;
    }
    check(status == 4, "the goal ended with status " + std::to_string(status) + ": " + reason);
    check(reached && reason.empty(), "the goal's result is not reached: " + reason);
    check(final_length == target, "final length " + std::to_string(final_length) +
                                      " is not the target " + std::to_string(target));

    // Its feedback: goal id, then length, speed, tip pose.
    int n = 0;
    double furthest = 0.0;
    Bytes fb;
    SampleInfo info;
    while (feedback->take_next_sample(&fb, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || fb.size() < 4 + 16 + 8 || std::memcmp(&fb[4], g.id, 16) != 0) continue;
        Reader f{fb};
        f.at = 4 + 16;
        double length = f.f64();
        double speed = f.f64();
        check(std::abs(speed) <= max_speed + 1e-12, "feedback speed beyond the goal's limit");
        furthest = n == 0 ? length : std::max(furthest, length);
        n++;
    }
    check(n > 3, "only " + std::to_string(n) + " feedback messages");
    check(furthest <= target + 1e-12, "feedback past the target: " + std::to_string(furthest));
    std::printf("fastdds_action: reached %.9f m exactly, %d feedback messages, never past it\n",
                final_length, n);

    // A goal beyond the travel: rejected.
    Goal bad = new_goal();
    Bytes rej = send_goal.call(goal_request(bad, max_length + 1.0, 0.0), 10);
    Reader rj{rej};
    check(rj.u8() == 0, "a goal beyond max_length was accepted");
    std::printf("fastdds_action: a goal beyond max_length was rejected; OK\n");
    p.dp->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(p.dp);
    return 0;
}
