//! The names rmw_zenoh_cpp gives a ROS 2 graph in Zenoh (docs/design.md of ros2/rmw_zenoh,
//! "Topic and Service name mapping to Zenoh key expressions" and "Graph Cache"): each
//! topic's data key expression, and the liveliness tokens through which nodes, publishers
//! and subscriptions are discovered (`ros2 node list`, `ros2 topic list -t`).

/// A message type as rmw_zenoh names it: its ROS name, its DDS name (in keys and tokens)
/// and its type hash (ROS 2 Jazzy and later: `RIHS01_` and the SHA-256 of its type
/// description, REP 2011).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageType {
    pub ros_name: &'static str,
    pub dds_name: &'static str,
    pub hash: &'static str,
}

/// `geometry_msgs/msg/Twist`.
pub const TWIST: MessageType = MessageType {
    ros_name: "geometry_msgs/msg/Twist",
    dds_name: "geometry_msgs::msg::dds_::Twist_",
    hash: "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
};

/// `geometry_msgs/msg/PoseStamped`.
pub const POSE_STAMPED: MessageType = MessageType {
    ros_name: "geometry_msgs/msg/PoseStamped",
    dds_name: "geometry_msgs::msg::dds_::PoseStamped_",
    hash: "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
};

/// `nav_msgs/msg/Odometry`.
pub const ODOMETRY: MessageType = MessageType {
    ros_name: "nav_msgs/msg/Odometry",
    dds_name: "nav_msgs::msg::dds_::Odometry_",
    hash: "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
};

/// The liveliness tokens' admin space.
const ADMIN_SPACE: &str = "@ros2_lv";

/// The QoS of every endpoint here, as a token writes it: reliable, volatile, keep last 10,
/// no deadline, lifespan or liveliness lease (the defaults, left empty as rmw_zenoh_cpp
/// leaves them).
pub const DEFAULT_QOS: &str = "::,10:,:,:,,";

/// What an entity is, as its token says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Publisher,
    Subscription,
}

impl Kind {
    fn code(self) -> &'static str {
        match self {
            Kind::Publisher => "MP",
            Kind::Subscription => "MS",
        }
    }
}

/// A ROS 2 node in one Zenoh session.
#[derive(Debug, Clone)]
pub struct Node {
    pub domain_id: u32,
    /// The session's Zenoh id, as Zenoh prints it.
    pub zid: String,
    /// The node's id within its session.
    pub id: u32,
    /// Its name; the namespace is the root.
    pub name: String,
}

impl Node {
    /// The node's liveliness token:
    /// `@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<name>`, an
    /// empty enclave and the root namespace written `%`.
    pub fn token(&self) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{}/NN/%/%/{}",
            self.domain_id, self.zid, self.id, self.id, self.name
        )
    }

    /// The liveliness token of entity `id` of this node, a `kind` on `topic` of type `ty`:
    /// the node's fields, then the topic with its `/` written `%`, the type, its hash and
    /// the QoS.
    pub fn endpoint_token(&self, id: u32, kind: Kind, topic: &str, ty: &MessageType) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{id}/{}/%/%/{}/{}/{}/{}/{DEFAULT_QOS}",
            self.domain_id,
            self.zid,
            self.id,
            kind.code(),
            self.name,
            mangle(topic),
            ty.dds_name,
            ty.hash
        )
    }
}

/// A topic's data key expression: `<domain>/<topic without its outer slashes>/<type>/<hash>`.
pub fn topic_key(domain_id: u32, topic: &str, ty: &MessageType) -> String {
    format!(
        "{domain_id}/{}/{}/{}",
        topic.trim_matches('/'),
        ty.dds_name,
        ty.hash
    )
}

/// The key expression a subscription listens on: the topic's, with any type hash, so that
/// a publisher of a distribution that sends none (Humble: `TypeHashNotSupported`) is heard.
pub fn subscription_key(domain_id: u32, topic: &str, ty: &MessageType) -> String {
    format!("{domain_id}/{}/{}/*", topic.trim_matches('/'), ty.dds_name)
}

/// A name in a token: each `/` written `%`, so that it is one key segment.
fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node() -> Node {
        Node {
            domain_id: 0,
            zid: "a1b2".into(),
            id: 0,
            name: "enclose_world".into(),
        }
    }

    #[test]
    fn keys_and_tokens_are_rmw_zenohs() {
        assert_eq!(
            topic_key(0, "/robot0/cmd_vel", &TWIST),
            "0/robot0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
        );
        assert_eq!(node().token(), "@ros2_lv/0/a1b2/0/0/NN/%/%/enclose_world");
        assert_eq!(
            node().endpoint_token(3, Kind::Subscription, "/robot0/pose", &POSE_STAMPED),
            format!(
                "@ros2_lv/0/a1b2/0/3/MS/%/%/enclose_world/%robot0%pose/geometry_msgs::msg::dds_::PoseStamped_/{}/::,10:,:,:,,",
                POSE_STAMPED.hash
            )
        );
        assert_eq!(
            subscription_key(7, "/a/pose", &ODOMETRY),
            "7/a/pose/nav_msgs::msg::dds_::Odometry_/*"
        );
    }
}
