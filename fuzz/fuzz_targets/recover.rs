//! Recovering a recording: any bytes give a complete recording, which the
//! MCAP reader reads whole with the messages and channels recovery counted,
//! or an error; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok((bytes, recovered)) = affcore::io::recover::recover_bytes(data) {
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
