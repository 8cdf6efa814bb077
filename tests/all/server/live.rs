//! The live channel (`GET /api/live`, src/server/live.rs): each message is answered exactly as
//! its POST, errors in the route's own envelope; the socket opens only for the server's own
//! page; at most `MAX_LIVE_SOCKETS` at once; closed on shutdown.

use std::time::Duration;

use cmdshape::server::{AppState, Config, Shutdown};
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::protocol::frame::coding::CloseCode;
use tokio_tungstenite::tungstenite::{Error as WsError, Message};
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

use crate::server::common::{app, design, post, without_timing};

type Socket = WebSocketStream<MaybeTlsStream<TcpStream>>;

/// A server of `config` on a free loopback port, and its state.
async fn serving(config: Config) -> (AppState, tokio::task::JoinHandle<std::io::Result<Shutdown>>) {
    let state = AppState::new(config);
    let server = tokio::spawn(cmdshape::server::serve(
        "127.0.0.1:0".parse().unwrap(),
        state.clone(),
    ));
    for _ in 0..1000 {
        if state.bound().is_some() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    (state, server)
}

/// Opens the live socket of `state`'s server as its page would (its own Origin), or with
/// `origin`.
async fn open(state: &AppState, origin: Option<&str>) -> Result<Socket, WsError> {
    let addr = state.bound().expect("bound");
    let mut req = format!("ws://{addr}/api/live")
        .into_client_request()
        .unwrap();
    let own = format!("http://{addr}");
    req.headers_mut()
        .insert("origin", origin.unwrap_or(&own).parse().unwrap());
    tokio_tungstenite::connect_async(req).await.map(|(s, _)| s)
}

/// Sends `message` (JSON text) and reads the answer.
async fn ask(socket: &mut Socket, message: &str) -> Value {
    socket.send(Message::text(message)).await.unwrap();
    read(socket).await
}

async fn read(socket: &mut Socket) -> Value {
    loop {
        let m = tokio::time::timeout(Duration::from_secs(60), socket.next())
            .await
            .expect("an answer within 60 s")
            .expect("the socket open")
            .expect("a message");
        match m {
            Message::Text(t) => return serde_json::from_str(t.as_str()).expect("JSON"),
            Message::Ping(_) | Message::Pong(_) => continue,
            other => panic!("not a text answer: {other:?}"),
        }
    }
}

#[tokio::test]
async fn a_message_is_answered_exactly_as_its_post() {
    let (state, _server) = serving(Config::default()).await;
    let mut socket = open(&state, None).await.unwrap();
    let (router, _) = app();
    let mut body = design("l1");
    body["output"] = json!({"profile_points": 101, "spectrum": {}, "sensitivity": {}});
    for (id, path, body) in [
        (1, "/api/design", body.clone()),
        (2, "/api/spectrum", json!({"design": design("closed_form")})),
        (3, "/api/sensitivity", json!({"design": design("l1")})),
    ] {
        let message = json!({"id": id, "path": path, "body": body}).to_string();
        let answer = ask(&mut socket, &message).await;
        let posted = post(&router, path, &body).await;
        assert_eq!(answer["id"], id, "{path}: the answer names its message");
        assert_eq!(answer["status"], 200, "{path}: {answer}");
        assert_eq!(posted.status.as_u16(), 200);
        assert!(
            answer["server_ms"].as_f64().is_some_and(|ms| ms >= 0.0),
            "{path}: the route's time in the server: {}",
            answer["server_ms"]
        );
        assert_eq!(
            without_timing(answer["body"].clone()),
            without_timing(posted.json()),
            "{path}: the socket's answer is the POST's"
        );
    }
}

#[tokio::test]
async fn errors_are_the_routes_own_and_the_socket_stays_open() {
    let (state, _server) = serving(Config::default()).await;
    let mut socket = open(&state, None).await.unwrap();
    let (router, _) = app();
    // the route's refusal, with its status, code and field, as the POST gets it
    let mut bad = design("l1");
    bad["rho"] = json!(-1.0);
    let answer = ask(
        &mut socket,
        &json!({"id": 7, "path": "/api/design", "body": bad}).to_string(),
    )
    .await;
    let posted = post(&router, "/api/design", &bad).await;
    assert_eq!(answer["status"], posted.status.as_u16());
    assert_eq!(answer["status"], 422);
    assert_eq!(answer["body"], posted.json());
    assert_eq!(answer["body"]["error"]["field"], "rho");
    // the body is passed on as its text: a duplicate key is refused as on the POST
    let dup =
        r#"{"id": 8, "path": "/api/design", "body": {"method": "l1", "method": "closed_form"}}"#;
    let answer = ask(&mut socket, dup).await;
    assert_eq!(answer["id"], 8);
    assert_eq!(answer["status"], 422, "{answer}");
    assert_eq!(answer["body"]["error"]["code"], "duplicate_key", "{answer}");
    assert_eq!(answer["body"]["error"]["field"], "method", "{answer}");
    // what the channel itself refuses, with its field
    for (message, id, field) in [
        (
            r#"{"id": 9, "path": "/api/simulate", "body": {}}"#.to_owned(),
            json!(9),
            json!("path"),
        ),
        ("not json".to_owned(), Value::Null, Value::Null),
        (
            r#"{"id": 10, "path": "/api/design"}"#.to_owned(),
            Value::Null,
            Value::Null,
        ),
        (
            r#"{"id": -1, "path": "/api/design", "body": {}}"#.to_owned(),
            Value::Null,
            Value::Null,
        ),
        (
            r#"{"id": 11, "path": "/api/design", "body": {}, "extra": 1}"#.to_owned(),
            Value::Null,
            Value::Null,
        ),
    ] {
        let answer = ask(&mut socket, &message).await;
        assert_eq!(answer["status"], 400, "{message}: {answer}");
        assert_eq!(answer["id"], id, "{message}: {answer}");
        assert_eq!(
            answer["body"]["error"]["code"], "invalid_live_message",
            "{message}"
        );
        assert_eq!(answer["body"]["error"]["field"], field, "{message}");
        assert!(
            answer["body"]["error"]["message"]
                .as_str()
                .unwrap()
                .contains("/api/design")
        );
    }
    socket.send(Message::binary(vec![1u8, 2, 3])).await.unwrap();
    let answer = read(&mut socket).await;
    assert_eq!(answer["body"]["error"]["code"], "invalid_live_message");
    // and after all of it the socket still answers
    let ok = ask(
        &mut socket,
        &json!({"id": 12, "path": "/api/design", "body": design("closed_form")}).to_string(),
    )
    .await;
    assert_eq!(
        (ok["id"].clone(), ok["status"].clone()),
        (json!(12), json!(200))
    );
}

#[tokio::test]
async fn only_the_servers_own_page_opens_it_and_a_plain_get_is_refused() {
    let (state, _server) = serving(Config::default()).await;
    match open(&state, Some("https://evil.example")).await {
        Err(WsError::Http(res)) => assert_eq!(res.status().as_u16(), 403),
        other => panic!(
            "a cross-origin page opened the socket: {:?}",
            other.map(|_| ())
        ),
    }
    let (router, _) = app();
    let plain = crate::server::common::get(&router, "/api/live").await;
    assert_eq!(plain.status.as_u16(), 400);
    assert_eq!(plain.error().0, "not_a_websocket");
}

#[tokio::test]
async fn sockets_past_the_limit_are_a_503_and_shutdown_closes_them() {
    let (state, server) = serving(Config::default()).await;
    let mut open_ones = Vec::new();
    for _ in 0..cmdshape::server::MAX_LIVE_SOCKETS {
        open_ones.push(open(&state, None).await.expect("within the limit"));
    }
    match open(&state, None).await {
        Err(WsError::Http(res)) => {
            assert_eq!(res.status().as_u16(), 503);
            assert_eq!(res.headers()["retry-after"], "1");
        }
        other => panic!("a socket past the limit opened: {:?}", other.map(|_| ())),
    }
    // one closed, one more opens
    open_ones.pop().unwrap().close(None).await.unwrap();
    let mut again = None;
    for _ in 0..200 {
        if let Ok(s) = open(&state, None).await {
            again = Some(s);
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    open_ones.push(again.expect("a socket opens once one closed"));
    state.begin_shutdown();
    for mut s in open_ones {
        loop {
            match tokio::time::timeout(Duration::from_secs(30), s.next())
                .await
                .expect("closed on shutdown")
            {
                Some(Ok(Message::Close(Some(frame)))) => {
                    assert_eq!(frame.code, CloseCode::Away);
                    break;
                }
                Some(Ok(_)) => continue,
                other => panic!("no close frame on shutdown: {other:?}"),
            }
        }
    }
    assert_eq!(server.await.unwrap().unwrap(), Shutdown::Drained);
}

#[tokio::test]
async fn a_message_over_the_body_limit_closes_the_socket_as_too_big() {
    let (state, _server) = serving(Config::default()).await;
    let mut socket = open(&state, None).await.unwrap();
    let big = format!(
        r#"{{"id": 1, "path": "/api/design", "body": {{"pad": "{}"}}}}"#,
        "x".repeat(cmdshape::server::MAX_LIVE_MESSAGE_BYTES)
    );
    // the server closes while the frame is still being written, or right after: no answer
    let _ = socket.send(Message::text(big)).await;
    let next = tokio::time::timeout(Duration::from_secs(30), socket.next())
        .await
        .expect("the socket ends");
    assert!(
        !matches!(next, Some(Ok(Message::Text(_) | Message::Binary(_)))),
        "an oversized message was answered: {next:?}"
    );
}

#[tokio::test]
async fn a_quick_message_is_not_held_behind_a_slow_one_and_closing_stops_the_slow_one() {
    let config = Config {
        budget: cmdshape::budget::Budget {
            fit_work: 1e15,
            design_fit_work: 1e15,
            ..cmdshape::budget::Budget::default()
        },
        ..Config::default()
    };
    let (state, _server) = serving(config).await;
    let mut socket = open(&state, None).await.unwrap();
    // seconds of clarabel without cutting planes (tests/all/server/availability.rs)
    let slow = json!({"basis": "ramped_sinusoid", "method": "l1", "solver": "clarabel",
                      "cutting_planes": false, "grid_points": 20000, "harmonics": 60});
    socket
        .send(Message::text(
            json!({"id": 1, "path": "/api/design", "body": slow}).to_string(),
        ))
        .await
        .unwrap();
    for _ in 0..2000 {
        if state.computations_running() == 1 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert_eq!(state.computations_running(), 1, "the slow design runs");
    let quick = ask(
        &mut socket,
        &json!({"id": 2, "path": "/api/design", "body": design("closed_form")}).to_string(),
    )
    .await;
    assert_eq!(
        quick["id"], 2,
        "the quick answer comes first: {}",
        quick["id"]
    );
    assert_eq!(quick["status"], 200);
    assert_eq!(state.computations_running(), 1, "the slow one still runs");
    // the page goes away: its slow design stops
    drop(socket);
    for _ in 0..6000 {
        if state.computations_running() == 0 {
            return;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    panic!("the slow design ran on after its socket closed");
}

/// A socket that sends nothing for `LIVE_IDLE` is closed, 1000 "idle" (tokio's paused clock:
/// the two minutes pass at once, and the close comes neither early nor late).
#[tokio::test(start_paused = true)]
async fn a_socket_idle_for_live_idle_is_closed() {
    let (state, _server) = serving(Config::default()).await;
    let mut socket = open(&state, None).await.unwrap();
    let opened = tokio::time::Instant::now();
    let closed = tokio::time::timeout(2 * cmdshape::server::LIVE_IDLE, async {
        loop {
            match socket.next().await {
                Some(Ok(Message::Close(Some(frame)))) => break frame,
                Some(Ok(Message::Ping(_) | Message::Pong(_))) => continue,
                other => panic!("expected the server's close: {other:?}"),
            }
        }
    })
    .await
    .expect("closed within twice the idle limit");
    let idle = opened.elapsed();
    assert_eq!(closed.code, CloseCode::Normal);
    assert_eq!(closed.reason.as_str(), "idle");
    assert!(
        idle >= cmdshape::server::LIVE_IDLE
            && idle < cmdshape::server::LIVE_IDLE + Duration::from_secs(1),
        "closed after {idle:?}, the limit {:?}",
        cmdshape::server::LIVE_IDLE
    );
}
