  .entry start
 halt
