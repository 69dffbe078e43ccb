  .space 0x7fffffff
 halt
