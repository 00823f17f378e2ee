//! Outside bytes never panic the CANopen parsers: random frames and mutations of valid ones
//! through the SDO codec, server and client, EMCY, NMT, heartbeat and SYNC decoding, PDO
//! unpacking, a node, and the drive driver (a stable-toolchain stand-in for the fuzz targets).

use canopen::cia402::State;
use canopen::drive::{Cia402Drive, CyclicMode, DriveCommand, DriveConfig, DriveScaling};
use canopen::emcy::Emcy;
use canopen::node::NodeCore;
use canopen::od::{Access, Entry, ObjectDictionary};
use canopen::pdo::{MappedObject, PdoMapping};
use canopen::sdo::{ClientMsg, SdoClient, SdoServer, ServerMsg};
use canopen::{NodeId, TxQueue, heartbeat, nmt, sync};
use hal::can::CanFrame;

struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn bytes(&mut self) -> ([u8; 8], usize) {
        let v = self.next().to_le_bytes();
        (v, (self.next() % 9) as usize)
    }

    /// A valid message's bytes with one to three bytes changed.
    fn mutate(&mut self, mut b: [u8; 8]) -> [u8; 8] {
        for _ in 0..(self.next() % 3 + 1) {
            b[(self.next() % 8) as usize] = self.next() as u8;
        }
        b
    }
}

fn od() -> ObjectDictionary<8> {
    let mut od = ObjectDictionary::new();
    od.insert(Entry::u16(0x6040, 0, Access::Rw, 0).mappable())
        .expect("room");
    od.insert(Entry::i32(0x6064, 0, Access::Ro, 0).mappable())
        .expect("room");
    od.insert(Entry::string(0x1008, 0, Access::Rw, "name"))
        .expect("room");
    od
}

#[test]
fn random_and_mutated_frames_never_panic() {
    let mut rng = XorShift(0x2545_f491_4f6c_dd1d);
    let (mut od, mut server) = (od(), SdoServer::new());
    let mut client = SdoClient::new(1_000);
    let valid = [
        ClientMsg::InitiateDownload {
            index: 0x1008,
            sub: 0,
            data: [0; 4],
            len: 0,
            size: 20,
        }
        .encode(),
        ClientMsg::DownloadSegment {
            toggle: false,
            data: [1; 7],
            len: 7,
            last: false,
        }
        .encode(),
        ClientMsg::InitiateUpload {
            index: 0x1008,
            sub: 0,
        }
        .encode(),
        ClientMsg::UploadSegment { toggle: false }.encode(),
        ServerMsg::UploadInit {
            index: 0x1008,
            sub: 0,
            data: [0; 4],
            len: 0,
            size: 12,
        }
        .encode(),
        ServerMsg::UploadSegment {
            toggle: false,
            data: [2; 7],
            len: 7,
            last: false,
        }
        .encode(),
    ];
    let mapping = PdoMapping::new(&[
        MappedObject::new(0x6040, 0, 16),
        MappedObject::new(0x6064, 0, 32),
    ])
    .expect("fits");
    let id = NodeId::new(1).expect("valid");
    let mut node = NodeCore::<160>::new(id, 0x0002_0192, "n", 10).expect("room");
    node.insert(Entry::u16(0x6040, 0, Access::Rw, 0).mappable())
        .expect("room");
    let mut tx = TxQueue::new();
    node.boot(0, &mut tx);
    let scaling = DriveScaling {
        counts_per_motor_rev: 4096.0,
        gear_ratio: 10.0,
        rated_torque_nm: 1.0,
    };
    let mut drive = Cia402Drive::new(DriveConfig::new(id, CyclicMode::Position, scaling));
    let cmd = DriveCommand {
        enable: true,
        target: 1.0,
        ..DriveCommand::default()
    };
    for k in 0..200_000u64 {
        let (random, len) = rng.bytes();
        let bytes = if k % 2 == 0 {
            random
        } else {
            rng.mutate(valid[(k as usize / 2) % valid.len()])
        };
        let data = &bytes[..if k % 2 == 0 { len } else { 8 }];
        let _ = ClientMsg::decode(data);
        let _ = ServerMsg::decode(data);
        let _ = server.on_request(data, &mut od);
        if !client.busy() {
            let _ = client.upload(k, 0x1008, 0);
        }
        let _ = client.on_response(k, data);
        let _ = client.poll(k);
        let _ = Emcy::decode(data);
        let _ = nmt::NmtCommand::decode(data);
        let _ = sync::decode(data);
        let _ = heartbeat::HeartbeatConsumer::new(10).on_heartbeat(k, data);
        let _ = mapping.unpack(&mut od, data);
        let _ = State::from_statusword(u16::from_le_bytes([bytes[0], bytes[1]]));
        let _ = PdoMapping::new(&[MappedObject::from_u32(rng.next() as u32)]);
        // The same bytes on a COB-ID of the predefined set (or any), to a node and a driver.
        let cob = match k % 4 {
            0 => 0x601,
            1 => {
                [0x000, 0x080, 0x201, 0x581, 0x701, 0x181, 0x281, 0x081][(rng.next() % 8) as usize]
            }
            _ => (rng.next() % 0x800) as u16,
        };
        let f = CanFrame::standard(cob, data).expect("valid");
        let _ = node.on_frame(k, &f, &mut tx);
        node.poll(k, &mut tx);
        let _ = drive.on_frame(k, &f);
        let _ = drive.update(k * 1_000, &cmd, &mut tx);
        while tx.pop().is_some() {}
    }
}
