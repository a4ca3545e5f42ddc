//! Integration tests of guider-bag, one module per topic.

mod bag_files;
mod cdr_bytes;
mod damage;
mod images;
mod python;
mod roundtrip;
mod samples;
mod schemas;
mod summary_table;
