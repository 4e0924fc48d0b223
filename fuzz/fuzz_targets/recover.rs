//! Recovering a recording: any bytes give a complete recording, which the
//! MCAP reader reads whole with the messages and channels recovery counted,
//! or an error; never a panic. Reading a recording's messages whole (what
//! `affcore study export` does) gives them or an error, never a panic; on
//! a recovered recording it gives every message recovery counted.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let shown = std::path::Path::new("input.mcap");
    let _ = affcore::io::recover::read_messages(data, shown);
    if let Ok((bytes, recovered)) = affcore::io::recover::recover_bytes(data) {
        let messages = affcore::io::recover::read_messages(&bytes, shown)
            .expect("the recovered recording's messages read");
        assert_eq!(messages.len() as u64, recovered.messages);
        let summary = mcap::Summary::read(&bytes)
            .expect("the recovered recording's summary reads")
            .expect("the recovered recording has a summary");
        let stats = summary.stats.expect("with its statistics");
        assert_eq!(stats.message_count, recovered.messages);
        assert_eq!(u64::from(stats.channel_count), recovered.channels);
        let mut read = 0;
        for message in mcap::MessageStream::new(&bytes).expect("the recovered recording opens") {
            message.expect("every recovered message reads");
            read += 1;
        }
        assert_eq!(read as u64, recovered.messages);
    }
});
