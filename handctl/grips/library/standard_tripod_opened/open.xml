<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="standard_tripod_opened open">
  <Digit1 iState="2" iVelocity="297" iStartTime="0" iSendTime="1188"/>
  <Digit2 iState="2" iVelocity="297" iStartTime="0" iSendTime="1200"/>
  <Digit3 iState="2" iVelocity="297" iStartTime="0" iSendTime="1248"/>
</Pregrasp>
