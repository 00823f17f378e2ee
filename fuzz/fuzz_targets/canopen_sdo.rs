//! SDO frames are outside bytes: the codec, a server over a dictionary and a client mid-transfer
//! must never panic.
#![no_main]

use canopen::od::{Access, Entry, ObjectDictionary};
use canopen::sdo::{ClientMsg, SdoClient, SdoServer, ServerMsg};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut od = ObjectDictionary::<4>::new();
    let _ = od.insert(Entry::u16(0x6040, 0, Access::Rw, 0));
    let _ = od.insert(Entry::string(0x1008, 0, Access::Rw, "drive"));
    let mut server = SdoServer::new();
    let mut client = SdoClient::new(1_000);
    let _ = client.upload(0, 0x1008, 0);
    for chunk in data.chunks(8) {
        let _ = ClientMsg::decode(chunk);
        let _ = ServerMsg::decode(chunk);
        let _ = server.on_request(chunk, &mut od);
        let _ = client.on_response(0, chunk);
    }
});
