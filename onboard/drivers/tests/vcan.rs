//! The SocketCAN backend on a virtual CAN interface, where the kernel offers one: frames both
//! ways (standard, extended, remote), filters, and a CANopen SDO exchange through two sockets.
//! Where `vcan0` does not exist and cannot be created (no vcan module, no CAP_NET_ADMIN), the
//! test says it was skipped and passes.

use std::time::{Duration, Instant};

use canopen::od::{Access, Entry, ObjectDictionary};
use canopen::sdo::{SdoClient, SdoServer, SdoStep};
use drivers::can::{Filter, SocketCanBus, open};
use embedded_can::nb::Can;
use hal::can::{CanFrame, ExtendedId, Frame};

fn vcan0() -> Result<(), String> {
    if open("vcan0").is_ok() {
        return Ok(());
    }
    let add = std::process::Command::new("ip")
        .args(["link", "add", "dev", "vcan0", "type", "vcan"])
        .output();
    let up = std::process::Command::new("ip")
        .args(["link", "set", "up", "vcan0"])
        .output();
    match (add, up, open("vcan0")) {
        (_, _, Ok(_)) => Ok(()),
        (Ok(a), _, Err(e)) => Err(format!(
            "{e}; `ip link add dev vcan0 type vcan`: {}",
            String::from_utf8_lossy(&a.stderr).trim()
        )),
        (Err(a), _, Err(e)) => Err(format!("{e}; `ip` did not run: {a}")),
    }
}

fn receive(bus: &mut SocketCanBus) -> Option<CanFrame> {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(1) {
        match bus.receive() {
            Ok(f) => return Some(f),
            Err(nb::Error::WouldBlock) => std::thread::sleep(Duration::from_millis(1)),
            Err(nb::Error::Other(e)) => panic!("vcan reported {e:?}"),
        }
    }
    None
}

#[test]
fn socketcan_backend_on_vcan0_or_skipped() {
    if let Err(why) = vcan0() {
        println!("SKIPPED: socketcan_backend_on_vcan0: no vcan0 on this kernel ({why})");
        return;
    }
    let mut a = open("vcan0").expect("opens");
    let mut b = open("vcan0").expect("opens");
    let std = CanFrame::standard(0x181, &[1, 2, 3, 4, 5, 6]).expect("valid");
    let ext = CanFrame::new(ExtendedId::new(0x1234_5678).expect("valid"), &[9]).expect("valid");
    let rtr =
        CanFrame::new_remote(hal::can::StandardId::new(0x701).expect("valid"), 1).expect("valid");
    for f in [std, ext, rtr] {
        a.transmit(&f).expect("sent");
        assert_eq!(receive(&mut b), Some(f));
    }
    // Only the SDO responses of node 5 pass b's filter.
    b.set_filters(&[Filter {
        id: 0x585,
        mask: 0x7FF,
    }])
    .expect("filters");
    a.transmit(&CanFrame::standard(0x181, &[0]).expect("valid"))
        .expect("sent");
    let sdo = CanFrame::standard(0x585, &[0x60, 0x17, 0x10, 0, 0, 0, 0, 0]).expect("valid");
    a.transmit(&sdo).expect("sent");
    assert_eq!(receive(&mut b), Some(sdo));
    b.set_filters(&[]).expect("filters");

    // An SDO download and upload between a client on `a` and a server on `b`.
    let mut od = ObjectDictionary::<4>::new();
    od.insert(Entry::string(0x1008, 0, Access::Rw, ""))
        .expect("room");
    let (mut client, mut server) = (SdoClient::new(1_000_000_000), SdoServer::new());
    let mut req = client
        .download(0, 0x1008, 0, b"tracked drive left")
        .expect("idle");
    for round in 0..2 {
        loop {
            a.transmit(&CanFrame::standard(0x605, &req).expect("valid"))
                .expect("sent");
            let r = receive(&mut b).expect("request arrives");
            let resp = server.on_request(r.data(), &mut od).expect("answers");
            b.transmit(&CanFrame::standard(0x585, &resp).expect("valid"))
                .expect("sent");
            match client.on_response(0, receive(&mut a).expect("response arrives").data()) {
                SdoStep::Send(next) => req = next,
                SdoStep::Done => break,
                other => panic!("{other:?}"),
            }
        }
        if round == 0 {
            req = client.upload(0, 0x1008, 0).expect("idle");
        }
    }
    assert_eq!(client.value(), b"tracked drive left");
    println!("socketcan_backend_on_vcan0: ran on vcan0");
}
