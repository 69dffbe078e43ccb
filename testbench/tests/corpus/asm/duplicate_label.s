a: nop
a: nop
 halt
