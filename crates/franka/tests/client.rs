use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tdectl_franka::state::TRAILER;
use tdectl_franka::{ClientSettings, FrankaError, MoveStatus, Robot, RobotState, COMMAND_SIZE};

/// A state packet: the fixture with message id `id` and the controller mode given.
fn state(id: u64, external: bool) -> Vec<u8> {
    let mut b =
        std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/state_v10.bin"))
            .unwrap();
    b[0..8].copy_from_slice(&id.to_le_bytes());
    b[TRAILER.1] = if external { 2 } else { 3 };
    b[TRAILER.4] = if external { 2 } else { 1 };
    b
}

fn read_request(tcp: &mut TcpStream) -> (u32, u32, Vec<u8>) {
    let mut h = [0u8; 12];
    tcp.read_exact(&mut h).unwrap();
    let word = |i: usize| u32::from_le_bytes(h[i..i + 4].try_into().unwrap());
    let mut payload = vec![0u8; word(8) as usize - 12];
    tcp.read_exact(&mut payload).unwrap();
    (word(0), word(4), payload)
}

fn reply(tcp: &mut TcpStream, command: u32, id: u32, payload: &[u8]) {
    let mut m = Vec::new();
    m.extend_from_slice(&command.to_le_bytes());
    m.extend_from_slice(&id.to_le_bytes());
    m.extend_from_slice(&(12 + payload.len() as u32).to_le_bytes());
    m.extend_from_slice(payload);
    tcp.write_all(&m).unwrap();
}

/// A fake robot on loopback: accepts one client, answers Connect with (status, version), and
/// hands the connection, the client's UDP address and its own UDP socket to `then`.
fn fake(
    status: u16,
    version: u16,
    then: impl FnOnce(TcpStream, SocketAddr, UdpSocket) + Send + 'static,
) -> (String, JoinHandle<()>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = format!("127.0.0.1:{}", listener.local_addr().unwrap().port());
    let h = std::thread::spawn(move || {
        let (mut tcp, peer) = listener.accept().unwrap();
        let (command, id, payload) = read_request(&mut tcp);
        assert_eq!(command, 0, "Connect first");
        assert_eq!(u16::from_le_bytes([payload[0], payload[1]]), 10, "the client offers version 10");
        let udp_port = u16::from_le_bytes([payload[2], payload[3]]);
        let mut r = [0u8; 8];
        r[0..2].copy_from_slice(&status.to_le_bytes());
        r[2..4].copy_from_slice(&version.to_le_bytes());
        reply(&mut tcp, 0, id, &r);
        let udp = UdpSocket::bind("127.0.0.1:0").unwrap();
        then(tcp, SocketAddr::new(peer.ip(), udp_port), udp);
    });
    (addr, h)
}

fn settings() -> ClientSettings {
    ClientSettings { tcp_timeout: Duration::from_millis(500), ..ClientSettings::default() }
}

#[test]
fn connect_exchange_states_and_torques_and_finish() {
    let (addr, server) = fake(0, 10, |mut tcp, client, udp| {
        udp.send_to(&state(1, false), client).unwrap();
        // Move: external controller (2), no motion generator (4), libfranka's deviations.
        let (command, id, payload) = read_request(&mut tcp);
        assert_eq!((command, payload.len()), (1, 56));
        assert_eq!(&payload[0..8], &[2, 0, 0, 0, 4, 0, 0, 0]);
        reply(&mut tcp, 1, id, &[1]); // kMotionStarted
        std::thread::sleep(Duration::from_millis(30));
        let mut buf = [0u8; 512];
        for k in 2..5u64 {
            udp.send_to(&state(k, true), client).unwrap();
            let (n, _) = udp.recv_from(&mut buf).unwrap();
            assert_eq!(n, COMMAND_SIZE);
            assert_eq!(u64::from_le_bytes(buf[0..8].try_into().unwrap()), k, "the command answers state {k}");
            let tau0 = f64::from_le_bytes(buf[314..322].try_into().unwrap());
            assert_eq!(tau0, k as f64);
            assert_eq!(buf[370], 0);
        }
        // The finishing command carries the flag; then the robot leaves the external controller.
        udp.send_to(&state(5, true), client).unwrap();
        let (_, _) = udp.recv_from(&mut buf).unwrap();
        assert_eq!((buf[313], buf[370]), (1, 1), "motion_generation_finished and torque_command_finished");
        udp.send_to(&state(6, false), client).unwrap();
        reply(&mut tcp, 1, id, &[0]); // kSuccess
        let _ = tcp.read(&mut buf);
    });
    let mut robot = Robot::connect(&addr, &settings()).unwrap();
    assert_eq!(robot.server_version(), 10);
    let mut s = RobotState::default();
    robot.receive_state(Duration::from_millis(500), &mut s).unwrap();
    assert_eq!(s.message_id, 1);
    robot.start_torque_control().unwrap();
    for k in 2..5u64 {
        let r = robot.receive_state(Duration::from_millis(500), &mut s).unwrap();
        assert_eq!(s.message_id, k);
        assert_eq!(r.skipped, 0);
        robot.send_torque(k, &[k as f64; 7], false).unwrap();
        assert_eq!(robot.poll_motion().unwrap(), None);
    }
    robot.finish_torque_control(&[0.0; 7]).unwrap();
    assert!(!robot.motion_running());
    drop(robot);
    server.join().unwrap();
}

#[test]
fn another_protocol_version_is_refused_naming_both() {
    for (status, version) in [(1, 9), (0, 11)] {
        let (addr, server) = fake(status, version, |_, _, _| {});
        let e = Robot::connect(&addr, &settings()).err().expect("refused");
        assert!(matches!(e, FrankaError::Version { server } if server == version), "{e}");
        let text = e.to_string();
        assert!(text.contains(&format!("version {version}")) && text.contains("version 10"), "{text}");
        server.join().unwrap();
    }
}

#[test]
fn a_short_packet_is_an_error_naming_its_size() {
    let (addr, server) = fake(0, 10, |_tcp, client, udp| {
        udp.send_to(&state(1, false)[..100], client).unwrap();
        std::thread::sleep(Duration::from_millis(200));
    });
    let mut robot = Robot::connect(&addr, &settings()).unwrap();
    let mut s = RobotState::default();
    let e = robot.receive_state(Duration::from_millis(500), &mut s).unwrap_err().to_string();
    assert!(e.contains("100 bytes") && e.contains("1377"), "{e}");
    drop(robot);
    server.join().unwrap();
}

#[test]
fn an_older_message_id_is_an_out_of_order_error_and_a_gap_is_counted() {
    let (addr, server) = fake(0, 10, |_tcp, client, udp| {
        for (k, id) in [5u64, 8, 7].into_iter().enumerate() {
            udp.send_to(&state(id, false), client).unwrap();
            std::thread::sleep(Duration::from_millis(if k == 0 { 20 } else { 60 }));
        }
    });
    let mut robot = Robot::connect(&addr, &settings()).unwrap();
    let mut s = RobotState::default();
    robot.receive_state(Duration::from_millis(500), &mut s).unwrap();
    let r = robot.receive_state(Duration::from_millis(500), &mut s).unwrap();
    assert_eq!((s.message_id, r.skipped), (8, 2));
    let e = robot.receive_state(Duration::from_millis(500), &mut s).unwrap_err();
    assert!(matches!(e, FrankaError::OutOfOrder { got: 7, last: 8 }), "{e}");
    assert_eq!(s.message_id, 8, "the state keeps the last one accepted");
    drop(robot);
    server.join().unwrap();
}

#[test]
fn a_silent_robot_is_an_error_after_the_time_allowed() {
    let (addr, server) = fake(0, 10, |_tcp, _client, _udp| std::thread::sleep(Duration::from_millis(300)));
    let mut robot = Robot::connect(&addr, &settings()).unwrap();
    let mut s = RobotState::default();
    let t = Instant::now();
    let e = robot.receive_state(Duration::from_millis(50), &mut s).unwrap_err();
    let waited = t.elapsed();
    assert!(matches!(e, FrankaError::Silent { .. }), "{e}");
    assert!(waited >= Duration::from_millis(50) && waited < Duration::from_millis(250), "{waited:?}");
    assert!(e.to_string().contains("stopped sending"), "{e}");
    drop(robot);
    server.join().unwrap();
}

#[test]
fn a_rejected_move_and_a_bad_reply_header_are_errors() {
    let (addr, server) = fake(0, 10, |mut tcp, client, udp| {
        udp.send_to(&state(1, false), client).unwrap();
        let (_, id, _) = read_request(&mut tcp);
        reply(&mut tcp, 1, id, &[6]); // kStartAtSingularPoseRejected
        let (_, _, _) = read_request(&mut tcp);
        // A header whose size is smaller than a header.
        tcp.write_all(&[3, 0, 0, 0, 1, 0, 0, 0, 5, 0, 0, 0]).unwrap();
        std::thread::sleep(Duration::from_millis(100));
    });
    let mut robot = Robot::connect(&addr, &settings()).unwrap();
    let e = robot.start_torque_control().unwrap_err();
    assert!(
        matches!(e, FrankaError::MotionEnded { status: MoveStatus::StartAtSingularPoseRejected, .. }),
        "{e}"
    );
    assert!(robot.send_torque(1, &[0.0; 7], false).is_err(), "no torque without a running motion");
    let e = robot.set_collision_behavior(&tdectl_franka::CollisionBehavior::uniform(20.0, 20.0)).unwrap_err();
    assert!(e.to_string().contains("size of 5 bytes"), "{e}");
    drop(robot);
    server.join().unwrap();
}

#[test]
fn a_non_finite_torque_is_never_sent() {
    let (addr, server) = fake(0, 10, |mut tcp, client, udp| {
        udp.send_to(&state(1, false), client).unwrap();
        let (_, id, _) = read_request(&mut tcp);
        reply(&mut tcp, 1, id, &[1]);
        udp.set_read_timeout(Some(Duration::from_millis(150))).unwrap();
        let mut buf = [0u8; 512];
        assert!(udp.recv_from(&mut buf).is_err(), "nothing was sent");
        // The client's drop stops the motion it left running.
        let (command, id, _) = read_request(&mut tcp);
        assert_eq!(command, 2, "StopMove");
        reply(&mut tcp, 2, id, &[0]);
    });
    let mut robot = Robot::connect(&addr, &settings()).unwrap();
    robot.start_torque_control().unwrap();
    let mut tau = [0.0; 7];
    tau[3] = f64::NAN;
    let e = robot.send_torque(1, &tau, false).unwrap_err();
    assert!(e.to_string().contains("non-finite"), "{e}");
    drop(robot);
    server.join().unwrap();
}
