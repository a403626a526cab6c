//! Lists the channels of MCAP files as read back: topic, schema, encodings, message count and
//! log time range (`cargo run -p cpnav-viz --example mcap_summary -- FILE...`).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let files: Vec<String> = std::env::args().skip(1).collect();
    if files.is_empty() {
        return Err("usage: mcap_summary FILE...".into());
    }
    for file in files {
        println!("{file}");
        for c in cpnav_viz::mcap::summarize(&file)? {
            println!(
                "  {:<14} {:<24} {}/{} {:>5} messages, log time {:.1}..{:.1} s",
                c.topic,
                c.schema,
                c.schema_encoding,
                c.message_encoding,
                c.messages,
                c.log_time_range.0 as f64 * 1e-9,
                c.log_time_range.1 as f64 * 1e-9
            );
        }
    }
    Ok(())
}
