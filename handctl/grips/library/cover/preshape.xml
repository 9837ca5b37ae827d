<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="cover preshape">
  <Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="594"/>
  <Digit2 iState="1" iVelocity="297" iStartTime="0" iSendTime="357"/>
  <Digit3 iState="1" iVelocity="297" iStartTime="0" iSendTime="357"/>
  <Digit4 iState="1" iVelocity="297" iStartTime="0" iSendTime="315"/>
  <Digit5 iState="1" iVelocity="297" iStartTime="0" iSendTime="322"/>
  <Digit6 iState="1" iVelocity="297" iStartTime="0" iSendTime="1296"/>
</Pregrasp>
