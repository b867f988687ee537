//! The tool table `[[tools]]`: entries range-checked at their own line (the same rules as `[tool]`), unique T
//! numbers, and a program whose `T… M6` has no entry refused at its program line, naming the table.

mod common;

use common::{line, program_job};
use job::Job;

/// Two tools: the wall with T1, the slot with T`slot_tool`.
fn program(slot_tool: u32) -> String {
    format!(
        "G21 G90\nT1 M6\nS11250 M3\nG0 X1345. Y5. Z335.\nG1 Z328. F300.\nG1 X1400. F2250.\nG0 Z335.\n\
         T{slot_tool} M6\nS15000 M3\nG0 X1345. Y25.\nG1 Z328. F300.\nG1 X1400. F1800.\nG0 Z335.\nM30\n"
    )
}

const TOOLS: &str =
    "\n[[tools]]\nnumber = 1\ndiameter_mm = 10.0\npitch_deg = [170.0, 190.0]\nhelix_deg = 30.0\n\
                     flute_length_mm = 25.0\n\n[[tools]]\nnumber = 2\ndiameter_mm = 6.0\n\
                     pitch_deg = [180.0, 180.0]\nhelix_deg = 30.0\nflute_length_mm = 15.0\n";

const PATH: &str = "program = \"two.nc\"\ntool_axis = [0.0, 0.0, -1.0]\n";

/// The job text with `edit` applied to the tool table, and its program using T`slot_tool` for the slot.
fn load(
    name: &str,
    edit: impl Fn(&str) -> String,
    slot_tool: u32,
) -> (Result<Job, job::JobError>, String) {
    let mut src = program_job(name, PATH, &[("two.nc", &program(slot_tool))]);
    src.text.push_str(&edit(TOOLS));
    std::fs::write(&src.file, &src.text).unwrap();
    (
        Job::load(std::path::Path::new(&src.file)).map(|(j, _)| j),
        src.text,
    )
}

#[test]
fn tool_table_loads_and_names_the_program_tools() {
    let (job, _) = load("ok", |t| t.to_string(), 2);
    let job = job.unwrap();
    assert_eq!(job.tools.len(), 2);
    assert_eq!(job.program_tools(), [1, 2]);
    assert_eq!(job.tool_entry(2).unwrap().diameter_mm, 6.0);
    assert!(job.tool_entry(0).is_none() && job.tool_entry(3).is_none());
}

#[test]
fn bad_entries_are_refused_at_their_own_line() {
    // The second entry's diameter: located at that line, keyed by the entry's index.
    let (e, text) = load(
        "diameter",
        |t| t.replace("diameter_mm = 6.0", "diameter_mm = 0.0"),
        2,
    );
    let e = e.unwrap_err().to_string();
    let at = line(&text, "diameter_mm = 0.0");
    assert!(
        e.contains(&format!("job.toml:{at}: tools[1].diameter_mm")),
        "{e}"
    );
    assert!(e.contains("0 < diameter ≤ 100 mm"), "{e}");
    // Pitch angles as [tool]'s rule.
    let (e, _) = load(
        "pitch",
        |t| t.replace("[180.0, 180.0]", "[180.0, 170.0]"),
        2,
    );
    assert!(e
        .unwrap_err()
        .to_string()
        .contains("pitches summing to 360°"));
    // A T number twice.
    let (e, text) = load("twice", |t| t.replace("number = 2", "number = 1"), 2);
    let e = e.unwrap_err().to_string();
    let second = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.starts_with("number = 1"))
        .nth(1)
        .unwrap()
        .0
        + 1;
    assert!(
        e.contains(&format!("job.toml:{second}: tools[1].number")),
        "{e}"
    );
}

#[test]
fn a_tool_change_without_an_entry_names_the_program_line_and_the_table() {
    let (e, _) = load("unknown", |t| t.to_string(), 3);
    let e = e.unwrap_err().to_string();
    // The first block cut with T3: line 10 of the program (`G0 X1345. Y25.`).
    assert!(
        e.contains("two.nc:10:") && e.contains("T3") && e.contains("[[tools]]"),
        "{e}"
    );
}
